"""The ``sysnav`` command (DESIGN.md section 7)."""
