"""Closed-form laws of the ladder's cheapest rungs: the rigid sphere (:mod:`.rigid`), the
Hertzian limit (:mod:`.hertz`) and the cylinder's rigid and Hertz forms (:mod:`.cylinder`).

Plain functions of lambda in Hertzian units, no solver: the geometries
(:mod:`leidensweep.geometry`), the figures and the tests read them.  Submodules are imported
where they are used; this package imports none of them itself.
"""
