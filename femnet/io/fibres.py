"""Fibre traces from files: CSV tables (2D and 3D) and CT-FIRE ``.mat`` results.

* CSV with 4 columns ``x0,y0,x1,y1``: one straight fibre per row;
* CSV with 3 columns ``fibre,x,y``: polyline vertices in order, rows of a
  fibre contiguous (labels may be any text);
* 3D (``dim=3``): 6 columns ``x0,y0,z0,x1,y1,z1`` or 4 columns ``fibre,x,y,z``;
* CT-FIRE's ``ctFIREout_*.mat`` (``data.Xa`` vertex coordinates, pixel
  column then row; ``data.Fa(i).v`` 1-based vertex lists of fibre ``i``).

Tables may be comma, semicolon, tab or whitespace separated, in UTF-8 (with
or without a byte-order mark), UTF-16/32 (with a mark, or UTF-16 without),
or any 8-bit code page (read as Latin-1).  The first row is a header when
none of the cells that must be numbers in its format is a number (all four,
or the last two of ``fibre,x,y``); otherwise it is data.  The polylines are
made into problems by :mod:`femnet.problem.fibres` (2D) and
:mod:`femnet.problem.fibres3d`.
"""

import codecs
import csv
import os

import numpy as np

from femnet.errors import FemnetError
from femnet.io.inputs import read_bytes


#: byte-order marks and the encodings they announce (UTF-32 before UTF-16: same start)
BOMS = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"),
        (codecs.BOM_UTF8, "utf-8-sig"), (codecs.BOM_UTF16_LE, "utf-16"),
        (codecs.BOM_UTF16_BE, "utf-16"))


def _decode(raw, path):
    """Text of a fibre table: a byte-order mark is honoured (UTF-8, UTF-16, UTF-32),
    BOM-less UTF-16 is recognised by its zero bytes, then UTF-8, else Latin-1
    (any 8-bit code page: numbers are ASCII, labels keep their identity)."""
    try:
        for bom, enc in BOMS:
            if raw.startswith(bom):
                return raw.decode(enc)
        if b"\x00" in raw:
            zeros_odd = raw[1::2].count(0) > 0.9 * (len(raw) // 2)
            zeros_even = raw[0::2].count(0) > 0.9 * (len(raw) // 2)
            if zeros_odd != zeros_even:
                return raw.decode("utf-16-le" if zeros_odd else "utf-16-be")
            raise FemnetError(f"{path}: not a text table (binary data)")
    except UnicodeDecodeError:
        raise FemnetError(f"{path}: cannot decode as Unicode text despite its byte-order mark") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _number(cell):
    """``float(cell)`` or None (``1_000``, which Python's float takes, is no number)."""
    if "_" in cell:
        return None
    try:
        return float(cell)
    except ValueError:
        return None


def _split(text):
    """Rows of cells: semicolon, tab or comma separated (the first of these in the
    first line), else whitespace; blank rows dropped, trailing empty cells
    (spreadsheet exports) removed.  Returns (rows, line numbers)."""
    lines = text.splitlines()
    first = next((ln for ln in lines if ln.strip()), "")
    sep = next((c for c in ";\t," if c in first), None)      # ';' first: decimal commas
    rows = csv.reader(lines, delimiter=sep) if sep else (ln.split() for ln in lines)
    out, where = [], []
    for k, r in enumerate(rows):
        r = [c.strip() for c in r]
        while r and not r[-1]:
            r.pop()
        if r:
            out.append(r)
            where.append(k + 1)
    return out, where


def _rows(path, dim=2):
    """(rows, line numbers) of the table's data, the header (if any) removed.

    The first row is a header when the cells that must be numbers in its format
    are none: all four of ``x0,y0,x1,y1``, the last two of ``fibre,x,y`` (the
    fibre label may be any text; 3D: all six of ``x0,y0,z0,x1,y1,z1``, the
    last three of ``fibre,x,y,z``).  So a table without a header keeps its
    first row, string fibre labels included.
    """
    try:
        rows, where = _split(_decode(read_bytes(path), path))
    except csv.Error as exc:
        raise FemnetError(f"{path}: cannot read as CSV text ({exc})") from None
    if not rows:
        raise FemnetError(f"{path}: empty fibre table")
    head = rows[0]
    numeric = head if len(head) != dim + 1 else head[1:]
    if all(_number(c) is None for c in numeric):
        if len(rows) > 1 and len(rows[1]) != len(head):
            raise FemnetError(f"{path}: line {where[0]}: a header of {len(head)} columns over "
                              f"data of {len(rows[1])}")
        return rows[1:], where[1:]
    return rows, where


#: the two table formats per dimension, for messages: (straight columns, polyline columns)
TABLE_FORMATS = {2: ("4 columns (x0,y0,x1,y1)", "3 (fibre,x,y)"),
                 3: ("6 columns (x0,y0,z0,x1,y1,z1)", "4 (fibre,x,y,z)")}


def read_fibres(path, names=False, dim=2):
    """List of (k, dim) vertex arrays from a CSV table or (2D) a CT-FIRE ``.mat`` file.

    ``dim`` 2: tables ``x0,y0,x1,y1`` or ``fibre,x,y``; 3: ``x0,y0,z0,x1,y1,z1``
    or ``fibre,x,y,z``.  With ``names``, also how the file calls each fibre,
    for messages (``fibre 'b'``, ``fibre on line 3``, ``fibre data.Fa(2)``;
    see :func:`~femnet.problem.fibres.problem_from_fibres`).
    """
    path = os.fspath(path)
    if path.lower().endswith(".mat"):
        if dim != 2:
            raise FemnetError(f"{path}: CT-FIRE files are 2D traces; a 3D table is a CSV")
        out = read_ctfire(path)
        return (out, [f"fibre data.Fa({i + 1})" for i in range(len(out))]) if names else out
    rows, where = _rows(path, dim)
    if not rows:
        raise FemnetError(f"{path}: no fibres (only a header)")
    ncol = len(rows[0])
    if ncol not in (dim + 1, 2 * dim):
        straight, poly = TABLE_FORMATS[dim]
        raise FemnetError(f"{path}: expected {straight} or {poly}, got {ncol}")
    labels, vals = [], []
    for k, r in enumerate(rows):
        line = where[k]
        if len(r) != ncol:
            raise FemnetError(f"{path}: line {line}: expected {ncol} columns, got {len(r)}")
        v = [_number(c) for c in (r if ncol == 2 * dim else r[1:])]
        if None in v:
            raise FemnetError(f"{path}: line {line}: not a number in {r}")
        if not np.all(np.isfinite(v)):
            raise FemnetError(f"{path}: line {line}: non-finite coordinate")
        vals.append(v)
        labels.append(r[0] if ncol == dim + 1 else k)
    vals = np.array(vals)
    if ncol == 2 * dim:
        out = [v.reshape(2, dim) for v in vals]
        return (out, [f"fibre on line {w}" for w in where]) if names else out
    labels = np.array(labels)
    brk = np.concatenate([[True], labels[1:] != labels[:-1]])
    starts = np.nonzero(brk)[0]
    uniq, counts = np.unique(labels[starts], return_counts=True)
    if counts.max() > 1:
        raise FemnetError(f"{path}: rows of a fibre must be contiguous (fibre "
                          f"{uniq[counts.argmax()]!s} appears twice)")
    out = np.split(vals, starts[1:])
    for lab, v in zip(labels[starts], out):
        if len(v) < 2:
            raise FemnetError(f"{path}: fibre {lab} has a single vertex")
    return (out, [f"fibre {lab!r}" for lab in labels[starts].tolist()]) if names else out


def read_ctfire(path):
    """Fibres of a CT-FIRE result (``ctFIREout_*.mat``), in pixel coordinates.

    ``data.Xa`` must be a real finite (vertices, 2 or 3) array and every
    ``data.Fa(i).v`` a vector of whole vertex numbers in ``1..len(Xa)``;
    anything else (complex or text coordinates, fractional or 2-D vertex
    lists) is refused, naming the field.
    """
    import scipy.io
    try:
        m = scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except NotImplementedError:   # scipy: "Please use HDF reader for matlab v7.3 files"
        raise FemnetError(f"{path}: a MATLAB v7.3 (HDF5) file; save it with -v7") from None
    except Exception as exc:  # scipy raises many types for a foreign file
        raise FemnetError(f"{path}: not a MATLAB .mat file ({type(exc).__name__})") from None
    data = m.get("data")
    if data is None or not hasattr(data, "Xa") or not hasattr(data, "Fa"):
        raise FemnetError(f"{path}: no CT-FIRE 'data' struct with fields Xa and Fa")
    X = np.asarray(data.Xa)
    if X.dtype.kind not in "iuf":
        raise FemnetError(f"{path}: data.Xa: expected real numbers, got {_kind(X)}")
    X = X.astype(float)
    if X.ndim == 1 and X.size in (2, 3):       # squeezed: one vertex
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] not in (2, 3):
        shape = f"a vector of {X.size}" if X.ndim == 1 else str(X.shape)
        raise FemnetError(f"{path}: data.Xa must be (vertices, 2 or 3), got {shape}")
    if not np.all(np.isfinite(X[:, :2])):
        k = int(np.argmin(np.isfinite(X[:, :2]).all(axis=1)))
        raise FemnetError(f"{path}: data.Xa: vertex {k + 1} has a non-finite coordinate")
    Fa = np.atleast_1d(data.Fa)
    out = []
    for i, f in enumerate(Fa):
        w = f"{path}: data.Fa({i + 1}).v"
        v = np.asarray(getattr(f, "v", f.get("v") if isinstance(f, dict) else None))
        if v.dtype.kind not in "iuf":
            raise FemnetError(f"{w}: expected vertex numbers, got {_kind(v)}")
        if v.ndim > 1 and sum(n > 1 for n in v.shape) > 1:
            raise FemnetError(f"{w}: expected a vector of vertex numbers, got shape {v.shape}")
        v = v.astype(float).ravel()
        if v.size < 2:
            raise FemnetError(f"{w}: must list at least 2 vertices")
        if not np.all((v == np.round(v)) & (v >= 1) & (v <= len(X))):
            bad = v[~((v == np.round(v)) & (v >= 1) & (v <= len(X)))][0]
            raise FemnetError(f"{w}: vertex number {bad:g} is not a whole number in 1..{len(X)}")
        out.append(X[v.astype(np.int64) - 1, :2])
    if not out:
        raise FemnetError(f"{path}: no fibres in data.Fa")
    return out


def _kind(a):
    """What a non-real array holds, for a message."""
    return {"c": "complex numbers", "b": "booleans", "U": "text", "S": "text",
            "O": "a cell array or struct"}.get(a.dtype.kind, str(a.dtype))
