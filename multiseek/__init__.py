"""multiseek."""
