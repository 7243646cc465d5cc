"""What a STEP or IGES file *is*, compared to tolerance: the determinism checks of generated files.

A script that builds geometry with numpy runs its linear algebra on OpenBLAS, whose kernels are
picked per processor (and by ``OPENBLAS_CORETYPE``): the same script writes coordinates that
differ in their last digits from one machine to the next (measured: up to 2.8e-8 mm on the
270 mm lofted last, whose poles come from an interpolation). Comparing bytes would make the
suite pass on one processor only, so these helpers compare what a file is:

* its structure exactly: every entity, reference (``#12``), name, string, enumeration,
  integer (degrees, multiplicities, IGES entity types and pointers other than the layout of
  the parameter section) and delimiter;
* every real number (coordinates, knots, weights) to ``RELATIVE_TOLERANCE`` times the file's
  size, the largest magnitude of any real in the reference file (at least 1): 2.7e-7 mm on the
  270 mm last, 10x the largest kernel-to-kernel difference measured, and far below any
  tolerance the suite or the docs use on geometry read from these files.

The STEP header's ``FILE_NAME`` (a time stamp and the author) is not part of what a file is and
is left out.
"""

from __future__ import annotations

import re
from pathlib import Path

RELATIVE_TOLERANCE = 1e-9

_REAL = re.compile(r"[+-]?(?:\d+\.\d*|\.\d+)(?:[EeDd][+-]?\d+)?$|[+-]?\d+[EeDd][+-]?\d+$")
_STEP_TOKEN = re.compile(
    r"'(?:[^']|'')*'|#\d+|\.[A-Za-z_][A-Za-z0-9_]*\.|[+-]?\d+\.\d*(?:[Ee][+-]?\d+)?"
    r"|[+-]?\d+|[A-Za-z_][A-Za-z0-9_]*|\S"
)


def _is_real(token: str) -> bool:
    return bool(_REAL.match(token))


def _real(token: str) -> float:
    return float(token.replace("D", "E").replace("d", "e"))


def step_tokens(path: Path) -> list[str]:
    """The tokens of a STEP file, without the FILE_NAME header entity."""
    text = Path(path).read_bytes().decode("latin-1")
    text = re.sub(r"FILE_NAME\s*\((?:'(?:[^']|'')*'|[^;'])*\)\s*;", "", text)
    return _STEP_TOKEN.findall(text)


def _split_params(data: str, pdelim: str = ",", rdelim: str = ";") -> list[str]:
    """IGES free-format parameters: Hollerith strings (``5HHello``) kept whole, delimiters kept."""
    out, i, cur = [], 0, ""
    while i < len(data):
        m = re.match(r"\s*(\d+)H", data[i:]) if not cur.strip() else None
        if m:
            n = int(m.group(1))
            start = i + m.end()
            out.append(data[i : start + n].strip())
            i = start + n
            cur = ""
            continue
        c = data[i]
        if c in (pdelim, rdelim):
            if cur.strip():
                out.append(cur.strip())
            out.append(c)
            cur = ""
        else:
            cur += c
        i += 1
    if cur.strip():
        out.append(cur.strip())
    return out


def iges_tokens(path: Path) -> list[str]:
    """The tokens of an IGES file: the start and global sections, the directory entries (less the
    two layout fields that depend on how many lines each entity's parameters take) and each
    entity's parameters, in entity order; the terminate section's counts of the first three
    sections."""
    lines = Path(path).read_bytes().decode("latin-1").splitlines()
    sec: dict[str, list[str]] = {}
    for ln in lines:
        ln = ln.ljust(80)
        sec.setdefault(ln[72], []).append(ln)
    tokens = ["S"] + [ln[:72].rstrip() for ln in sec.get("S", [])]
    tokens += ["G"] + _split_params("".join(ln[:72] for ln in sec.get("G", [])))
    d = sec.get("D", [])
    tokens.append("D")
    for a, b in zip(d[0::2], d[1::2]):
        f1 = [a[k : k + 8].strip() for k in range(0, 72, 8)]
        f2 = [b[k : k + 8].strip() for k in range(0, 72, 8)]
        del f1[1]  # the pointer to the entity's first parameter line
        del f2[3]  # the entity's number of parameter lines
        tokens += f1 + f2
    params: dict[int, str] = {}
    for ln in sec.get("P", []):
        params[int(ln[64:72])] = params.get(int(ln[64:72]), "") + ln[:64]
    tokens.append("P")
    for de in sorted(params):
        tokens += [str(de)] + _split_params(params[de])
    t = sec.get("T", [""])[0]
    tokens += ["T", t[0:8], t[8:16], t[16:24]]
    return tokens


def tokens_of(path: Path) -> list[str]:
    return iges_tokens(path) if Path(path).suffix.lower() in (".igs", ".iges") else step_tokens(path)


def differences(made: Path, reference: Path) -> str | None:
    """None when ``made`` is ``reference`` to tolerance, else one line saying where they differ."""
    a, b = tokens_of(made), tokens_of(reference)
    if len(a) != len(b):
        return f"{made.name}: {len(a)} tokens, the reference has {len(b)}"
    reals = [abs(_real(t)) for t in b if _is_real(t)]
    tol = RELATIVE_TOLERANCE * max([1.0] + reals)
    worst = 0.0
    for i, (x, y) in enumerate(zip(a, b)):
        if x == y:
            continue
        if _is_real(x) and _is_real(y):
            dev = abs(_real(x) - _real(y))
            worst = max(worst, dev)
            if dev <= tol:
                continue
            return f"{made.name}: token {i}: {x} vs {y} (differs by {dev:.3g}, tolerance {tol:.3g})"
        return f"{made.name}: token {i}: {x!r} vs {y!r} (context: {' '.join(b[max(0, i - 8) : i])})"
    return None
