"""The gesture-hri command-line tool."""
