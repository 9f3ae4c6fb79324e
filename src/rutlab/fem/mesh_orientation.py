"""Material axes per element from a mesh file (fibre directions of cord layers), read and written.

What is read, for the elements of one element set:

* **Abaqus** ``.inp`` (the form an Abaqus user writes for cord plies): the ``*SOLID SECTION`` of
  the set names ``ORIENTATION=``; that ``*ORIENTATION`` (``SYSTEM=RECTANGULAR``,
  ``DEFINITION=COORDINATES``, the defaults) gives on its first data line either the points
  a, b (and optionally the origin c) of one local system for all the set's elements, or the name
  of a ``*DISTRIBUTION`` with ``LOCATION=ELEMENT`` whose data lines give a and b per element
  (``element id or element set, a1, a2, a3, b1, b2, b3``; a first line with an empty label is
  the default for elements not listed).  An optional second data line ``axis, angle`` adds a
  rotation by ``angle`` (deg) about the local axis 1, 2 or 3.
* **any other format meshio reads** (Gmsh ``$ElementData``, VTU cell data, ...): the cell data
  fields ``fibre_a`` and ``fibre_b`` (3 components each), the same points a and b per element.

Local system (Abaqus, Analysis User's Guide, "Orientations", rectangular system by coordinates):
e1 = (a - c)/|a - c|, e3 = e1 x (b - c) normalised, e2 = e3 x e1; the additional rotation by psi
about e_k turns the other two, e_i' = cos psi e_i + sin psi e_j, e_j' = -sin psi e_i + cos psi e_j
for (i, j, k) cyclic.  The frame's rows (e1, e2, e3) are the material axes of
:class:`rutlab.fem.materials.Orthotropic`: 1 along the cords, 3 through the layer.  A rotation
about 3 of the frame (t, n x t, n) by the cord angle is exactly
:func:`rutlab.fem.materials.orthotropic.fibre_frames` (t, n, angle).

Errors (:class:`InputError`, elements by their file ids): an oriented set with no orientation in
the file (no section, no ``ORIENTATION=``, no cell data), an unknown orientation or distribution
name, an element of the set neither listed nor defaulted, a definition other than coordinates,
a zero vector a or one parallel to b.

Writing (:func:`orientation_keywords`): the Abaqus blocks that give each set's frames per element
(distribution table, distribution, orientation, solid section), so that a file written by
:func:`rutlab.fem.mesh_io.write_hex_mesh` reads back to the same frames to round-off.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from rutlab.core.errors import InputError
from rutlab.fem.abaqus_text import keyword_lines

FIELDS = ("fibre_a", "fibre_b")
"""Cell data names of the points a and b in formats other than Abaqus."""


def frames_from_points(a: np.ndarray, b: np.ndarray, where: str = "orientation",
                       ids: np.ndarray | None = None) -> np.ndarray:
    """(n, 3, 3) frames, rows (e1, e2, e3), of the rectangular systems through points a and b
    (origin at 0; module docstring).  A zero a or an a parallel to b raises InputError naming the
    first such element (``ids``: their file ids)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
    la = np.linalg.norm(a, axis=1)
    e3 = np.cross(a, b)
    l3 = np.linalg.norm(e3, axis=1)
    bad = ~((la > 0.0) & (l3 > 1e-12 * la * np.maximum(np.linalg.norm(b, axis=1), 1e-300)))
    if bad.any():
        k = int(np.argmax(bad))
        name = int(ids[k]) if ids is not None else k
        raise InputError(f"{where} element {name}", f"a = {a[k].tolist()}, b = {b[k].tolist()}",
                         "a non-zero point a and a point b off the line through a (local axis 1 along a, "
                         "axis 2 in the plane of a and b)")
    e1 = a / la[:, None]
    e3 = e3 / l3[:, None]
    return np.ascontiguousarray(np.stack([e1, np.cross(e3, e1), e3], axis=1))


def rotate_about(frames: np.ndarray, axis: int, angle_deg: float) -> np.ndarray:
    """The frames turned by ``angle_deg`` about their own axis 1, 2 or 3 (module docstring)."""
    if axis not in (1, 2, 3):
        raise InputError("*ORIENTATION rotation axis", axis, "1, 2 or 3 (a local axis)")
    k = axis - 1
    i, j = (k + 1) % 3, (k + 2) % 3
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    out = frames.copy()
    out[:, i] = c * frames[:, i] + s * frames[:, j]
    out[:, j] = -s * frames[:, i] + c * frames[:, j]
    return out


def read_set_frames(path: str | Path, element_sets: Mapping[str, np.ndarray], element_id: np.ndarray,
                    names: list[str], cell_data: Mapping[str, np.ndarray] | None = None,
                    key: str = "tire.materials") -> dict[str, np.ndarray]:
    """Set name -> (n, 3, 3) frames of its elements (in the set's order) for each of ``names``,
    from the file (module docstring).  ``cell_data``: name -> (element_count, 3) arrays of the
    hexahedra (non-Abaqus formats); ``element_id``: the file ids, for lookups and messages."""
    path = Path(path)
    if path.suffix.lower() == ".inp":
        return _abaqus_frames(path, element_sets, element_id, names, key)
    data = cell_data or {}
    missing = [f for f in FIELDS if f not in data]
    out = {}
    for name in names:
        if missing:
            raise InputError(f"{key}[{name}].orientation", "file",
                             f"cell data {list(FIELDS)} in {path.name} (found {sorted(data)}), or a cord_angle")
        idx = element_sets[name]
        out[name] = frames_from_points(data["fibre_a"][idx], data["fibre_b"][idx], f"{path.name} set {name}",
                                       element_id[idx])
    return out


def _numbers(parts: list[str], line: str, where: str, allowed: tuple[int, ...] = (6,)) -> list[float]:
    """The numbers of a data line's fields; their count must be one of ``allowed``."""
    try:
        values = [float(v) for v in parts if v.strip()]
    except ValueError:
        raise InputError(where, line, "numbers after the label") from None
    if len(values) not in allowed:
        raise InputError(where, line, " or ".join(map(str, allowed)) + " numbers (points a, b" +
                         (", origin c)" if 9 in allowed else ")"))
    return values


def _abaqus_frames(path: Path, element_sets: Mapping[str, np.ndarray], element_id: np.ndarray,
                   names: list[str], key: str) -> dict[str, np.ndarray]:
    sections: dict[str, str] = {}                 # ELSET (upper) -> orientation name (upper)
    orientations: dict[str, list[str]] = {}       # name -> data lines
    distributions: dict[str, list[str]] = {}      # name -> data lines
    definition: dict[str, str] = {}
    mode, current = None, None
    for kw, opts, line in keyword_lines(path):
        if kw is not None:
            mode = None
            if kw == "*SOLID SECTION" and "ORIENTATION" in opts and "ELSET" in opts:
                sections[opts["ELSET"].upper()] = opts["ORIENTATION"].upper()
            elif kw == "*ORIENTATION" and "NAME" in opts:
                current = opts["NAME"].upper()
                orientations[current] = []
                definition[current] = opts.get("DEFINITION", "COORDINATES").upper()
                if opts.get("SYSTEM", "RECTANGULAR").upper() != "RECTANGULAR":
                    raise InputError(f"{path.name} *ORIENTATION {opts['NAME']}", opts["SYSTEM"], "SYSTEM=RECTANGULAR")
                mode = "orientation"
            elif kw == "*DISTRIBUTION" and "NAME" in opts:
                if opts.get("LOCATION", "ELEMENT").upper() != "ELEMENT":
                    raise InputError(f"{path.name} *DISTRIBUTION {opts['NAME']}", opts["LOCATION"], "LOCATION=ELEMENT")
                current = opts["NAME"].upper()
                distributions[current] = []
                mode = "distribution"
            continue
        if mode == "orientation":
            orientations[current].append(line)
        elif mode == "distribution":
            distributions[current].append(line)
    row_of_id = {int(i): k for k, i in enumerate(element_id)}
    sets_upper = {s.upper(): s for s in element_sets}
    out = {}
    for name in names:
        where = f"{key}[{name}].orientation"
        ori = sections.get(name.upper())
        if ori is None:
            raise InputError(where, "file", f"a *SOLID SECTION, ELSET={name}, ORIENTATION=... in {path.name} "
                             f"(sections with orientations: {sorted(sections) or 'none'}), or a cord_angle")
        if ori not in orientations:
            raise InputError(f"{path.name} *SOLID SECTION ELSET={name}", ori,
                             f"an *ORIENTATION of the file: {sorted(orientations) or 'none'}")
        if definition[ori] != "COORDINATES":
            raise InputError(f"{path.name} *ORIENTATION {ori}", f"DEFINITION={definition[ori]}",
                             "DEFINITION=COORDINATES (points a and b, or a distribution of them per element)")
        lines = orientations[ori]
        if not lines:
            raise InputError(f"{path.name} *ORIENTATION {ori}", "no data line", "a, b (, c) or a distribution name")
        idx = element_sets[name]
        first = [v.strip() for v in lines[0].split(",") if v.strip()]
        if len(first) == 1 and not re.fullmatch(r"[-+.\deE]+", first[0]):
            frames = _distribution_frames(path, distributions, first[0].upper(), idx, element_id, row_of_id,
                                          element_sets, sets_upper)
        else:
            v = _numbers(first, lines[0], f"{path.name} *ORIENTATION {ori}", (6, 9))
            c = np.array(v[6:9]) if len(v) == 9 else np.zeros(3)
            one = frames_from_points(np.array(v[0:3]) - c, np.array(v[3:6]) - c, f"{path.name} *ORIENTATION {ori}")
            frames = np.repeat(one, idx.size, axis=0)
        if len(lines) > 1:
            parts = [p.strip() for p in lines[1].split(",") if p.strip()]
            try:
                axis, angle = int(float(parts[0])), float(parts[1]) if len(parts) > 1 else 0.0
            except (ValueError, IndexError):
                raise InputError(f"{path.name} *ORIENTATION {ori}", lines[1], "'axis, angle' (axis 1-3, angle deg)") from None
            frames = rotate_about(frames, axis, angle)
        out[name] = frames
    return out


def _distribution_frames(path: Path, distributions: dict, dist: str, idx: np.ndarray, element_id: np.ndarray,
                         row_of_id: dict, element_sets: Mapping[str, np.ndarray], sets_upper: dict) -> np.ndarray:
    where = f"{path.name} *DISTRIBUTION {dist}"
    if dist not in distributions:
        raise InputError(f"{path.name} *ORIENTATION", dist, f"a *DISTRIBUTION of the file: {sorted(distributions) or 'none'}")
    points = np.full((element_id.size, 6), np.nan)
    default = None
    for line in distributions[dist]:
        parts = [p.strip() for p in line.split(",")]
        label, values = parts[0], _numbers(parts[1:], line, where)
        if not label:
            default = values
        elif label.lstrip("-").isdigit():
            if int(label) not in row_of_id:
                raise InputError(where, label, "an element id of the file's hexahedra")
            points[row_of_id[int(label)]] = values
        elif label.upper() in sets_upper:
            points[element_sets[sets_upper[label.upper()]]] = values
        else:
            raise InputError(where, label, f"an element id or one of the element sets {sorted(element_sets)}")
    mine = points[idx]
    unset = np.isnan(mine[:, 0])
    if unset.any():
        if default is None:
            shown = ", ".join(str(int(i)) for i in element_id[idx][unset][:10])
            raise InputError(where, f"{int(unset.sum())} elements not listed (ids {shown})",
                             "a line per element of the set, or a default first line with an empty label")
        mine[unset] = default
    return frames_from_points(mine[:, :3], mine[:, 3:], where, element_id[idx])


def orientation_keywords(element_sets: Mapping[str, np.ndarray], frames: Mapping[str, np.ndarray],
                         materials: Mapping[str, str] | None = None) -> list[str]:
    """Abaqus lines that give each set in ``frames`` (name -> (n, 3, 3), the set's elements in
    order) its frames per element: a ``*DISTRIBUTION`` of a = e1, b = e2 (element ids 1, 2, ... in
    file order, as meshio numbers them), its ``*ORIENTATION`` and a ``*SOLID SECTION`` (material
    name from ``materials``, default the set name)."""
    lines = []
    for name, f in frames.items():
        idx = np.asarray(element_sets[name])
        f = np.asarray(f, dtype=np.float64).reshape(idx.size, 3, 3)
        table, dist, ori = f"{name}_ORI_TABLE", f"{name}_ORI_DIST", f"{name}_ORI"
        lines += [f"*DISTRIBUTION TABLE, NAME={table}", "COORD3D, COORD3D",
                  f"*DISTRIBUTION, NAME={dist}, LOCATION=ELEMENT, TABLE={table}"]
        lines += [f"{e + 1}, " + ", ".join(f"{v:.17g}" for v in np.concatenate([fr[0], fr[1]]))
                  for e, fr in zip(idx.tolist(), f)]
        lines += [f"*ORIENTATION, NAME={ori}, DEFINITION=COORDINATES", dist, "3, 0.",
                  f"*SOLID SECTION, ELSET={name}, MATERIAL={(materials or {}).get(name, name)}, ORIENTATION={ori}"]
    return lines
