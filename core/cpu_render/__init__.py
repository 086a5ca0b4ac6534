"""The CPU renderer: per-pixel fragments of every tet, the exact reference image (quadrature
along each ray) and the compositor that draws a given order with the pre-integrated table.
"""
