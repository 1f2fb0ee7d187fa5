"""sim (see ARCHITECTURE.md section 1)."""
