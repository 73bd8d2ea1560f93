"""CSV tables with ``#`` comment lines (``femnet bulk -o FILE.csv``), written atomically."""

from femnet.errors import FemnetError
from femnet.io.atomic import atomic_open


def write_table(path, comments, rows):
    """Write ``path`` atomically: a ``# comment`` line for each of ``comments``,
    then ``rows`` (sequences of already formatted cells) comma separated."""
    lines = [f"# {c}" for c in comments] + [",".join(r) for r in rows]
    try:
        with atomic_open(path, "w") as fh:
            fh.write("\n".join(lines) + "\n")
    except OSError as exc:
        raise FemnetError(f"cannot write {path}: {exc.strerror}") from None
