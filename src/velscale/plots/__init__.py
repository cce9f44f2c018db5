"""velscale.plots."""
