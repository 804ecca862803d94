"""Where a study's rows live: ``parts/part-NNNNNN.parquet`` per finished chunk and the
consolidated ``results.parquet``, both written atomically."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from harness.runfolder import atomic_write


def _table(rows: list[dict]) -> pa.Table:
    names: dict[str, None] = {}
    for r in rows:
        names.update(dict.fromkeys(r))
    return pa.Table.from_pylist([{n: r.get(n) for n in names} for r in rows])


class Store:
    """``DIR/parts/part-NNNNNN.parquet`` per finished chunk, ``DIR/results.parquet``
    consolidated after each (both written to a temporary name and renamed)."""

    def __init__(self, out: Path, keys: list[str]):
        self.out = Path(out)
        self.parts = self.out / "parts"
        self.keys = keys
        self.rows: dict[str, dict] = {}
        self.next_part = 0

    def load(self) -> None:
        """Read the rows of every part already written (for ``resume``)."""
        files = sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []
        for f in files:
            number = f.stem.removeprefix("part-")
            if not number.isdigit():
                continue  # not a part this store wrote
            self.next_part = max(self.next_part, int(number) + 1)
            try:
                rows = pq.read_table(f).to_pylist()
            except Exception:  # a torn or foreign file: its variants run again
                continue
            for r in rows:
                if isinstance(r.get("variant_id"), str):
                    self.rows.setdefault(r["variant_id"], r)

    def add(self, rows: list[dict]) -> None:
        """Write ``rows`` not yet recorded as a new part, then ``results.parquet``."""
        if not rows:
            return
        self.parts.mkdir(parents=True, exist_ok=True)
        new = [r for r in rows if r["variant_id"] not in self.rows]
        if new:
            path = self.parts / f"part-{self.next_part:06d}.parquet"
            self.next_part += 1
            table = _table(new)
            atomic_write(path, lambda p: pq.write_table(table, p))
        for r in new:
            self.rows[r["variant_id"]] = r
        self.write_results()

    def table(self) -> pa.Table:
        """Every recorded row, ordered by seed, the varied keys and variant id."""
        rows = sorted(self.rows.values(), key=self._order)
        return _table(rows)

    def _order(self, r: dict):
        def k(v):
            return (0, v, "") if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, 0, str(v))
        return (r.get("seed", 0), *[k(r.get(key)) for key in self.keys], r["variant_id"])

    def write_results(self) -> None:
        """Rewrite ``results.parquet`` from the recorded rows (whole, renamed into place)."""
        table = self.table()
        atomic_write(self.out / "results.parquet", lambda p: pq.write_table(table, p))


def read_results(out: Path | str) -> pa.Table:
    """``DIR/results.parquet`` as a table."""
    return pq.read_table(Path(out) / "results.parquet")
