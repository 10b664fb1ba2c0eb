"""Reading and writing capture data: overlays, videos, spill files, the run folder's layout."""
