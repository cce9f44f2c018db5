"""velscale.control."""
