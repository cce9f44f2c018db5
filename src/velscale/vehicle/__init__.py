"""velscale.vehicle."""
