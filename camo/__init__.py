"""The CAMO neural solver (conditional encoder, collaborative decoder). Not implemented yet."""
