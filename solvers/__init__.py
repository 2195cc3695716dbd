"""Solvers of the MOMTSP environment. Each knows the core (``momtsp_env``) and nothing of the others."""
