"""relaxations: placeholder package; see the open issues."""
