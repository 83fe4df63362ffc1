"""``python -m derivation``: regenerate ``generated/`` (or check it with ``--check``).

Writes, for every built-in spec, ``<name>.c`` and ``<name>.h``; then
``manifest.json`` (spec hashes, SymPy version, parameter tables) and
``derivation_report.md`` (the audit). Prints how long each stage took.
``--check`` writes nothing and exits with status 1 when any committed file
differs from what would be generated.
"""

from __future__ import annotations

import argparse
import difflib
import sys
import time
from pathlib import Path

from .pipeline import generate_all


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m derivation", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files; write nothing")
    parser.add_argument("--out", type=Path, default=None, help="target directory (default: the generated package)")
    args = parser.parse_args(argv)
    if args.out is None:
        import generated

        args.out = Path(generated.__file__).parent

    started = time.perf_counter()
    files, timings = generate_all()
    total = time.perf_counter() - started
    for stage, seconds in timings.items():
        print(f"{stage:<28s} {seconds:7.2f} s")
    print(f"{'total':<28s} {total:7.2f} s")

    if args.check:
        stale = []
        for name, text in sorted(files.items()):
            path = args.out / name
            current = path.read_text() if path.exists() else None
            if current != text:
                stale.append(name)
                diff = difflib.unified_diff(
                    (current or "").splitlines(),
                    text.splitlines(),
                    f"committed/{name}",
                    f"regenerated/{name}",
                    lineterm="",
                    n=1,
                )
                print("\n".join(list(diff)[:20]))
        if stale:
            print(f"generated/ is stale: {', '.join(stale)} differ; run `nox -s derive`", file=sys.stderr)
            return 1
        print(f"generated/ is up to date ({len(files)} files)")
        return 0

    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in sorted(files.items()):
        (args.out / name).write_text(text)
    print(f"wrote {len(files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
