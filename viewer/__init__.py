"""Interactive and headless inspection of run folders in pyvista (``nodeflow view RUN_DIR``)."""
