"""Thin routes: validate through :mod:`schemas`, call one solver function, shape the response."""
