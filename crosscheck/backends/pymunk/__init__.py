"""The ``pymunk`` backend: the bodies' callbacks and the backend."""
