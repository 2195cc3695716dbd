"""The CAMO neural solver (paper §IV): conditional encoder, collaborative decoder, POMO-REINFORCE.

``get_solver("camo")`` / ``get_solver("camo-ia")`` (see :mod:`camo.solver`), ``momtsp train`` (see
:mod:`camo.train`), :class:`camo.policy.CAMOPolicy` for the AEC env.
"""
