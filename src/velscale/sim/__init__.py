"""velscale.sim."""
