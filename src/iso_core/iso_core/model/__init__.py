"""model (see ARCHITECTURE.md section 1)."""
