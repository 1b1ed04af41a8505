"""Developer tools of the project (generated files)."""
