"""analysis (see ARCHITECTURE.md section 1)."""
