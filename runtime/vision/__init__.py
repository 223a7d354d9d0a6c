"""Vision: camera geometry, colour labelling and detectors of the cognition loop."""
