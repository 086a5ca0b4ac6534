"""The tetrahedral mesh model (``tetmesh.TetMesh``), file readers and writers, and the
crack-free split of hexahedra, wedges and pyramids into tets.
"""
