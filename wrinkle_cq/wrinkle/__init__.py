"""The wrinkle operators (paper sections 3 and 4) and what they need around them.

``operators`` (``parametric_wrinkle``, ``energy_wrinkle``, ``WrinkleResult``), ``parametric``
(the displacement), ``energy`` (paving, amplitude), ``strips`` (Gauss-Bonnet), ``region`` (the
(s, t) grid), ``rebuild`` (B-spline fits, deviation), ``splice`` (cutting and sewing the patch
in), ``imprint`` (a curve put onto the shell) and ``offset`` (geodesic offset curves).

Imports ``geometry``, ``io`` and ``geodesics``.
"""
