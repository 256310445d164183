"""Pictures: top-down world renders and (later) scene-graph drawings."""
