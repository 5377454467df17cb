"""Visualization: Matplotlib figures and Meshcat replays (HTML files and a live server)."""
