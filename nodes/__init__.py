"""Face-capture nodes for nodeflow (one node per module), registered by entry point."""
