"""``isolab controllers``: the catalogue with its design status."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

NAME = "controllers"
HELP = "list the controller catalogue and which controllers are designed / passed"
DESCRIPTION = ("List the catalogue controllers of SPEC section 7 (two-story F1..BA4, six-story F/FA/BA x and y)\n"
               "with feedback set, objective, filter, feed-forward, and the design status found in DIR.\n\n"
               "example: isolab controllers --building two_story")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--building", default=None, choices=("two_story", "six_story"), help="default: both")
    p.add_argument("--dir", default="controllers", help="artifact directory (default controllers/)")
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    from iso_core.control.artifact import load_selection
    from iso_core.control.catalogue import CATALOGUE
    rows: list[dict[str, Any]] = []
    for building, entries in CATALOGUE.items():
        if args.building and building != args.building:
            continue
        for e in entries:
            path = Path(args.dir) / building / f"{e.name}.json"
            sel = load_selection(path) if path.is_file() else None
            rows.append({"building": building, "name": e.name, "direction": e.direction,
                         "feedback": list(e.feedback), "objective": e.objective,
                         "input_filter": None if e.input_filter is None else
                         {"f_g_hz": round(e.input_filter.w_g / (2 * 3.141592653589793), 3),
                          "zeta_g": e.input_filter.zeta_g},
                         "feedforward": e.feedforward, "artifact": str(path) if path.is_file() else None,
                         "status": sel["status"] if sel else "not designed"})
    if args.json:
        print(json.dumps({"controllers": rows}, indent=2))
        return 0
    print(f"{'building':10} {'name':6} {'dir':3} {'objective':9} {'filter':12} {'ff':3} {'status':14} feedback")
    for r in rows:
        filt = "-" if r["input_filter"] is None else f"KT {r['input_filter']['f_g_hz']:.1f} Hz"
        print(f"{r['building']:10} {r['name']:6} {r['direction']:3} {r['objective']:9} {filt:12} "
              f"{'yes' if r['feedforward'] else 'no':3} {r['status']:14} {','.join(r['feedback'])}")
    return 0
