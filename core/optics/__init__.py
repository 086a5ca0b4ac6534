"""Optics: transfer functions, the pre-integration table (front scalar, back scalar,
l' = 1 - 2^-l) and the lighting model shared by the CPU and GPU renderers.
"""
