"""paper_figures: placeholder package; see the open issues."""
