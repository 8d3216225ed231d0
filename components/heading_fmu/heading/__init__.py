"""Pure model of the heading controller: the wrapped PI law, waypoints, and heading metrics.

numpy only; the FMU slave in components/heading_fmu adapts it.
"""
