"""What the routes call: rovers, the run manager, live fan-out, overlays, scoring, the Rerun viewer."""
