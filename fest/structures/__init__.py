"""Structures: histories, Extended Sequence Trees and Factored-EST (thesis Ch. 3)."""
