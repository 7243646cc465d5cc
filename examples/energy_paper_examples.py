"""The paper's surface-energy examples (§4.3) on the bundled fixtures.

Runs unmodified in CQ-editor (``show_object`` shows each result as its named parts, the three
lasts side by side beside the mold) and as plain Python
(``python examples/energy_paper_examples.py`` prints a summary and writes the STEP files beside
this file). The paper does not give its beta: 0.05 on the mold, 0.01 on the last (at 0.05 the
last's long pavings would need amplitudes above its 7.25 mm radius of curvature near the
heel, which the operator refuses as self-intersecting).

* Fig. 13, the ellipsoid mold: C = the free rim loop (``freeBoundary()``; edges 2, 5, 8, 11), e = 15 mm, 30 strips,
  threshold 0.1.
* Figs. 14-16, the shoe last: C = the feather line (``chain()`` through the edge nearest a point
  on it: edges 0, 1), the rim between the last's
  sides and its bottom, both sides of it (the leather wraps over it), 31 geodesics per side =
  30 strips, thresholds 0.2 and 0.1 (Fig. 16) and 0.05 (Fig. 14's lower value).

What ours gives (measured with this script; ``wrinkles`` = pavings / 2 as the paper counts):
the ellipsoid 22 pavings (11 wrinkles), 41.1 mm2 extra material targeted and 41.1 measured on
the output's pavings. The last (total K* 3.81 over both sides): 0.2 -> 11 pavings, 0.1 -> 16,
0.05 -> 18, taking up 52.9, 34.2 and 27.8 mm2 over their pavings, their targets (48.9, 31.3
and 24.6 on the whole output shell, which also counts the area changed beside the pavings at
the crease; the script prints both), with the inward pavings (5, 8, 9) flipped outward: moving a crease
along the bisector of its normals changes the neighbouring area at first order, and on this
convex crease no inward amplitude below the 7.25 mm radius of curvature reaches its target.
Those are the default, material-exact amplitudes (:mod:`wrinkle_cq.wrinkle.material`). With
``amplitude_model="paper"`` (the paper's boundary-length rule) the ellipsoid measures 38.7 mm2
and the last -196, +278, -151 mm2: the first-order term swamps the paper's estimate there.
The paper got 6 and 9 pavings at 0.2 and 0.1 on its own last: the count depends on the
last's curvature near its feather line (ours is a sharp crease with the strips' K* from both
sides summed) and on beta, so only the trend (a higher threshold, fewer and larger wrinkles)
is comparable, not the numbers.
"""

from pathlib import Path

import cadquery as cq

import wrinkle_cq as wq

if "show_object" not in globals():  # plain Python: write the result instead of showing it

    def show_object(obj, name=None, options=None):
        wq.write_step(obj.shape, Path(__file__).with_name(f"{name or 'result'}.step"))


FIX = Path(__file__).resolve().parent.parent / "fixtures" / "step"


def run(name, select, extent, threshold, beta=0.05, **kw):
    """Energy wrinkles along the chain ``select`` picks on the fixture ``name`` (a Workplane)."""
    wp = select(cq.Workplane().add(wq.read_step(FIX / f"{name}.step")))
    r = wp.wrinkleEnergy(extent, 30, beta=beta, threshold=threshold, **kw)
    rep = r.report
    print(
        f"{name} threshold {threshold:g}: total K* {sum(s['K'] for s in rep['strips']):.3f}, "
        f"{len(rep['pavings'])} pavings = {rep['wrinkles']:g} wrinkles, extra material target "
        f"{rep['area_increase_predicted']:.1f} mm2, measured {rep['area_increase_measured']:.1f} mm2 over the "
        f"pavings ({rep['area'].get('increase_measured', 0.0):.1f} on the whole shell), "
        f"{len(rep['sign_flipped'])} flipped, {len(rep['unreachable'])} out of reach"
    )
    return r


def rim(wp):  # the mold's only free chain
    return wp.freeBoundary()


def feather_line(wp):  # the edge nearest a point on the feather line, grown to its smooth loop
    return wp.edges(cq.selectors.NearestToPointSelector((150.0, 37.0, 4.0))).chain()


show_object(run("ellipsoid_mold", rim, 15.0, 0.1).result, name="ellipsoid_energy_wrinkles")
for k, thr in enumerate((0.2, 0.1, 0.05)):  # the three lasts side by side along +y, beside the mold
    r = run("shoe_last", feather_line, 15.0, thr, beta=0.01, side="both").result
    r.loc = cq.Location((0.0, 150.0 * (k + 1), 0.0))
    show_object(r, name=f"last_rim_threshold_{thr:g}")
