"""Where the cold numba compile of a run goes: the time per compiled function.

    PYTHONPATH=src .venv/bin/python scripts/compile_profile.py [--controller proposed]
        [--reproduce] [--keep-cache DIR] [--cli COMMAND ARGS...]

Runs, in this process, with ``NUMBA_CACHE_DIR`` pointed at a fresh temporary folder
(an empty cache, unless ``--keep-cache DIR`` names one), the import of the package and
the first ``simulate`` of the paper scenario (0.1 s) with the controller asked for
(``--reproduce``: every controller of the paper study, as ``reproduce`` runs them), or
(``--cli``) a whole command line, e.g. ``--cli simulate examples/scenarios/paper.toml
--out /tmp/x``. numba's event API (``numba.core.event``, kind ``numba:compile``) times
every function it compiles or loads from the cache, in CPU seconds of the compiling
thread (so other load on the machine does not inflate them); the table lists them by
*exclusive* time (the compiles nested in a function's own are subtracted), then the
totals: import, first run, the compile time and the time spent loading cached machine
code.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from typing import Any


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controller", default="proposed", help="the paper run's controller")
    ap.add_argument("--reproduce", action="store_true", help="all four paper controllers")
    ap.add_argument("--keep-cache", metavar="DIR", help="use (and keep) this cache folder")
    ap.add_argument("--top", type=int, default=25, help="rows of the table (default 25)")
    ap.add_argument(
        "--cli", nargs=argparse.REMAINDER, metavar="ARGS", help="run this command line instead"
    )
    args = ap.parse_args(argv)

    cache = args.keep_cache or tempfile.mkdtemp(prefix="numba-profile-")
    os.environ["NUMBA_CACHE_DIR"] = cache  # before numba is imported

    from numba.core import event

    inclusive: dict[str, float] = defaultdict(float)
    exclusive: dict[str, float] = defaultdict(float)
    calls: dict[str, int] = defaultdict(int)
    stack: list[tuple[str, float, float]] = []  # (name, start, nested time)

    class CompileTimer(event.Listener):
        def on_start(self, ev: Any) -> None:
            disp = ev.data["dispatcher"]
            py = getattr(disp, "py_func", None)
            name = f"{getattr(py, '__module__', '?')}.{getattr(py, '__qualname__', disp)}"
            stack.append((name, time.thread_time(), 0.0))

        def on_end(self, ev: Any) -> None:
            name, start, nested = stack.pop()
            took = time.thread_time() - start
            inclusive[name] += took
            exclusive[name] += took - nested
            calls[name] += 1
            if stack:
                parent, pstart, pnested = stack[-1]
                stack[-1] = (parent, pstart, pnested + took)

    event.register("numba:compile", CompileTimer())

    cpu0 = os.times()
    t0 = time.perf_counter()
    import pneumatic_suspension as ps

    t_import = time.perf_counter() - t0
    controllers = (
        ("passive", "backstepping", "eso_backstepping", "proposed")
        if args.reproduce
        else (args.controller,)
    )
    t1 = time.perf_counter()
    if args.cli:
        from pneumatic_suspension.cli import main as cli_main

        code = cli_main(args.cli)
        if code != 0:
            print(f"the command exited with {code}", file=sys.stderr)
        controllers = (" ".join(args.cli),)
    else:
        for name in controllers:
            ps.simulate(ps.paper_scenario(name), duration=0.1)
    t_run = time.perf_counter() - t1
    cpu1 = os.times()

    rows = sorted(exclusive.items(), key=lambda kv: -kv[1])
    width = max((len(n) for n, _ in rows[: args.top]), default=10)
    print(f"{'function':<{width}}  {'calls':>5}  {'excl s':>8}  {'incl s':>8}")
    for name, excl in rows[: args.top]:
        print(f"{name:<{width}}  {calls[name]:>5}  {excl:>8.3f}  {inclusive[name]:>8.3f}")
    if len(rows) > args.top:
        rest = sum(v for _, v in rows[args.top :])
        print(f"{f'... {len(rows) - args.top} more':<{width}}  {'':>5}  {rest:>8.3f}")
    total = sum(exclusive.values())
    cpu = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    print(
        f"\nimport {t_import:.2f} s, first run(s) of {', '.join(controllers)} {t_run:.2f} s; "
        f"numba compile/load events {total:.2f} s over {sum(calls.values())} functions; "
        f"CPU (user+sys) {cpu:.2f} s; cache {cache}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
