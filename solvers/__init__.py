"""Numerics of stribeck: free-floating arm model, redundancy resolvers, friction, simulation.

Nothing in this package knows about HTTP; ``service`` wraps it and ``schemas`` describes its wire
format.
"""
