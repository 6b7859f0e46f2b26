"""Helpers shared by the tests: an independent model of the loop, FMU fixtures."""
