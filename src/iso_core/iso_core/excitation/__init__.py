"""excitation (see ARCHITECTURE.md section 1)."""
