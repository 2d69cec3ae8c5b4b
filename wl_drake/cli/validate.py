"""``wl-drake validate``: load and check a site file, print a summary (the site layer only, so the
command starts in a fraction of a second: it imports no tracker, plant, figure or Dask)."""

import argparse

from wl_drake.site import describe_scenario, load_scenario, resolve_scenario


def cmd_validate(args: argparse.Namespace) -> int:
    path = resolve_scenario(args.scenario)
    scenario = load_scenario(path)
    print(f"file:            {path}")
    print(describe_scenario(scenario))
    print("OK: scenario is valid")
    return 0


__all__ = ["cmd_validate"]
