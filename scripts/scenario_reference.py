"""Write docs/scenario-reference.md: every scenario, sweep and tuning file field, from the
schema (pneumatic_suspension.reference).

    .venv/bin/python scripts/scenario_reference.py           # write it
    .venv/bin/python scripts/scenario_reference.py --check   # exit 1 if it is stale

tests/test_reference.py runs the check: after a change to a field (its description,
default, bounds), a controller or an example file, run this script and commit the page.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pneumatic_suspension._io import write_text
from pneumatic_suspension.reference import field_reference

PAGE = Path(__file__).resolve().parents[1] / "docs" / "scenario-reference.md"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args()
    text = field_reference()
    if args.check:
        current = PAGE.read_text(encoding="utf-8") if PAGE.exists() else ""
        if current != text:
            print(f"{PAGE} is stale: run scripts/scenario_reference.py", file=sys.stderr)
            return 1
        print(f"{PAGE} is up to date")
        return 0
    write_text(PAGE, text)
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
