"""One marked section of benchmarks/RESULTS.md, replaced in place by each benchmark script."""
from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def write_section(text: str, begin: str, end: str, path: Path = RESULTS) -> None:
    """Replace the text between the ``begin`` and ``end`` markers of ``path`` by ``text`` (which carries
    the markers itself); append it when the markers are absent; create the file when it is."""
    if path.exists():
        old = path.read_text()
        if begin in old and end in old:
            head, rest = old.split(begin, 1)
            _, tail = rest.split(end, 1)
            path.write_text(head + text.rstrip("\n") + tail)
            return
        path.write_text(old.rstrip("\n") + "\n\n" + text)
        return
    path.write_text("# Benchmark results\n\n" + text)
