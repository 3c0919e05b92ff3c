"""The world: vehicle models and their integration (pure), the simulator node, recording and replay."""
