"""Teaching: drawings, Chapter 4 figures, widgets, classroom tools, exercises."""
