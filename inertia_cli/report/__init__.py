"""Rendering of results (text, JSON, plots, HTML). Renders only, never computes."""
