"""Solid mechanics of the sphere: material constants, meshes of its meridian, the linear
elastic sphere (stiffness, mass, factorisations on demand), the finite-strain (neo-Hookean)
body, its static Newton and the dry-contact validation problems.

This layer knows no film and no lambda: lengths are in units of R and stresses in E.
"""
