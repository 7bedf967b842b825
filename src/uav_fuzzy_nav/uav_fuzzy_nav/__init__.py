"""Cascaded fuzzy reactive navigation core."""
