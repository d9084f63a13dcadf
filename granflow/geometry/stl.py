"""Reading STL triangle meshes (binary and ASCII)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

# binary STL: 80-byte header, uint32 count, then per triangle 12 float32 + uint16
_BINARY_TRIANGLE = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)),
                             ("attribute", "<u2")])
assert _BINARY_TRIANGLE.itemsize == 50


def read_stl(path: Path) -> np.ndarray:
    """Triangles (T, 3, 3) [triangle, vertex, xyz] of an ASCII or binary STL file.

    Facet normals in the file are ignored (they are often wrong; the walls are two-sided).
    Raises FileNotFoundError when there is no such file and ValueError naming the path
    (and the line, for ASCII) when the file is not a valid STL.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"STL file {str(path)!r} does not exist")
    data = path.read_bytes()
    # the size test comes first: binary headers may also begin with "solid"
    if len(data) >= 84:
        count = int.from_bytes(data[80:84], "little")
        if len(data) == 84 + 50 * count:
            tris = np.frombuffer(data, _BINARY_TRIANGLE, count=count, offset=84)
            return _checked(path, tris["vertices"].astype(np.float64))
    if data.lstrip()[:5].lower() != b"solid":
        raise ValueError(
            f"{str(path)!r} is not an STL file: not binary (the size, {len(data)} bytes, "
            f"does not match the triangle count in the header) and not ASCII (it does not "
            f"start with 'solid')")
    return _checked(path, _parse_ascii(path, data.decode("latin-1")))


def _parse_ascii(path: Path, text: str) -> np.ndarray:
    tokens = [(line_no, tok) for line_no, line in enumerate(text.splitlines(), 1)
              for tok in line.split()]
    vertices: list[list[float]] = []
    pos = 0

    def fail(expected: str) -> ValueError:
        if pos < len(tokens):
            line_no, tok = tokens[pos]
            got = f"line {line_no}: expected {expected}, got {tok!r}"
        else:
            got = f"expected {expected}, got the end of the file"
        return ValueError(f"{str(path)!r} is not a valid ASCII STL file: {got}")

    def expect(word: str) -> None:
        nonlocal pos
        if pos >= len(tokens) or tokens[pos][1].lower() != word:
            raise fail(repr(word))
        pos += 1

    def numbers(what: str) -> list[float]:
        nonlocal pos
        try:
            values = [float(tokens[pos + j][1]) for j in range(3)]
        except (IndexError, ValueError):
            raise fail(f"three numbers after {what!r}") from None
        pos += 3
        return values

    while pos < len(tokens):
        expect("solid")
        # the solid's name (may have spaces) runs up to the first facet / endsolid
        while pos < len(tokens) and tokens[pos][1].lower() not in ("facet", "endsolid"):
            pos += 1
        while pos < len(tokens) and tokens[pos][1].lower() == "facet":
            pos += 1
            expect("normal")
            numbers("normal")
            expect("outer")
            expect("loop")
            for _ in range(3):
                expect("vertex")
                vertices.append(numbers("vertex"))
            expect("endloop")
            expect("endfacet")
        expect("endsolid")
        # an optional name after endsolid, then maybe another solid
        while pos < len(tokens) and tokens[pos][1].lower() != "solid":
            pos += 1
    return np.array(vertices, dtype=np.float64).reshape(-1, 3, 3)


def _checked(path: Path, tris: np.ndarray) -> np.ndarray:
    if tris.shape[0] == 0:
        raise ValueError(f"STL file {str(path)!r} contains no triangles")
    if not np.isfinite(tris).all():
        bad = int(np.flatnonzero(~np.isfinite(tris).all(axis=(1, 2)))[0])
        raise ValueError(f"STL file {str(path)!r} has a non-finite vertex coordinate "
                         f"(triangle {bad})")
    return np.ascontiguousarray(tris)
