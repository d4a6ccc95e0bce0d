"""bench: placeholder package; see the open issues."""
