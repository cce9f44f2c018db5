"""The velocity-scaling block (paper §2.2-3, eq. 9-22). Public API is assembled here."""
