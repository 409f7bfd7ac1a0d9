"""``simlidar report DIR``: DIR/report.png and DIR/report.md, the dataset at a glance."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="dataset report: distances, points per person vs distance, actions, bodies, part visibility")
    p.add_argument("dir", help="dataset folder written by simlidar generate or demo")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.viz.report import write_report

    png, md = write_report(args.dir)
    print(f"wrote {png} and {md}")
    return 0
