"""``curve``: wrinkles along curves drawn on the bundled upper (examples/upper_flex_wrinkles.py)
end to end (read, section, project/imprint, fans, fit, splice, write STEP), beside the same
wrinkle on an edge chain of the same length.

* loop around the upper (a closed section, imprinted into all four faces) beside the same
  wrinkle given by the edges of that loop in the shell already imprinted (written to STEP
  and read back, so both rows read, wrinkle and write the same geometry);
* the vamp flex line (a section from margin to margin, ends pulled back, kept on the surface)
  beside the same wrinkle (same taper) along the same curve on the surface given as a wire (no
  section, no pull-back: what that curve handling adds). A curve that ends inside a face has
  no edge-chain twin (it cannot be imprinted), hence this baseline.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from . import FIXTURES

VAMP = ((200.0, 0.0, 60.0), (1.0, 0.0, 0.0))
LOOP = ((140.0, 0.0, 37.2), (0.094, 0.0, 1.0))


def _job(src: Path, out: Path, c, amplitude, extent, count, **kw) -> tuple[float, dict]:
    import wrinkle_cq as wq

    t0 = time.perf_counter()
    res = wq.parametric_wrinkle(wq.read_step(src), c, amplitude, extent, count, side="both", **kw)
    wq.write_step(res.topods_shape, out)
    return time.perf_counter() - t0, res.report


def bench_curve() -> list[dict]:
    import wrinkle_cq as wq

    from ..geometry.curves import Section
    from ..geometry.shell import Shell
    from ..wrinkle.imprint import imprint

    src = FIXTURES / "shoe_upper.step"
    wq.parametric_wrinkle(wq.read_step(FIXTURES / "sphere_cap.step"), [1], 1.0, 5.0, 4)  # warm the kernels
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # loop: the curve beside its edge chain in the pre-imprinted shell
        shell = Shell(wq.read_step(src).wrapped)
        imp = imprint(shell, Section(*LOOP).wire(shell.shape), 1.0, 5.0)
        pre = tmp / "upper_with_loop.step"
        wq.write_step(imp.shape, pre)
        pre_shell = Shell(wq.read_step(pre).wrapped)
        mids = [Shell(imp.shape).edge_info(Shell(imp.shape).edge_index(e)).midpoint for e in imp.edges]
        chain = [
            min(range(pre_shell.n_edges), key=lambda i: float(((pre_shell.edge_info(i).midpoint - m) ** 2).sum()))
            for m in mids
        ]
        params = (1.0, 5.0, 24)
        t_curve, r_curve = min(
            (_job(src, tmp / "a.step", Section(*LOOP), *params) for _ in range(2)), key=lambda x: x[0]
        )
        t_edges, r_edges = min((_job(pre, tmp / "b.step", chain, *params) for _ in range(2)), key=lambda x: x[0])
        rows.append(
            {
                "name": "loop around the upper (section)",
                "size": round(r_curve["boundary"]["length"], 1),
                "ours_s": t_curve,
                "baseline": "its edge chain",
                "baseline_s": t_edges,
                "ratio": t_edges / t_curve,
                "error_ours": r_curve["fit"]["max_deviation"],
                "error_baseline": r_edges["fit"]["max_deviation"],
                "note": f"imprinting adds {100 * (t_curve / t_edges - 1):.0f} % (target <= 50 %); chain "
                f"{r_edges['boundary']['length']:.1f} mm; size = length of C (mm); error = fit deviation (mm)",
            }
        )
        # vamp: the section beside the same curve on the surface as a wire
        imp_v = imprint(shell, Section(*VAMP).wire(shell.shape), 1.0, 8.0)
        params = (1.5, 8.0, 5)
        t_curve, r_curve = min(
            (_job(src, tmp / "c.step", Section(*VAMP), *params) for _ in range(2)), key=lambda x: x[0]
        )
        taper = r_curve["parameters"]["taper"][0]  # the same wrinkle: the taper the section run chose
        t_wire, r_wire = min(
            (_job(src, tmp / "d.step", imp_v.curve, *params, taper=taper) for _ in range(2)), key=lambda x: x[0]
        )
        rows.append(
            {
                "name": "vamp flex line (section)",
                "size": round(r_curve["boundary"]["length"], 1),
                "ours_s": t_curve,
                "baseline": "same curve as a wire",
                "baseline_s": t_wire,
                "ratio": t_wire / t_curve,
                "error_ours": r_curve["fit"]["max_deviation"],
                "error_baseline": r_wire["fit"]["max_deviation"],
                "note": f"section + projection + pull-back add {100 * (t_curve / t_wire - 1):.0f} %; ends pulled back "
                f"{r_curve['boundary']['curve']['pulled_back'][0]:.2f} / "
                f"{r_curve['boundary']['curve']['pulled_back'][1]:.2f} mm",
            }
        )
    return rows
