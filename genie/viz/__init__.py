"""Pictures and recordings of a run: overlays drawn on frames and BEVs, and the Rerun recording."""
