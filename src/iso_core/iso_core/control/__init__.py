"""control (see ARCHITECTURE.md section 1)."""
