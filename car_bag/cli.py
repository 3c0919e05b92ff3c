"""``car bag info|export|recover``: inspect, export or repair bags."""
from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bag_command", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="files, duration, start, end and topics of a bag")
    info.add_argument("bag", help="bag folder or .mcap file")
    export = sub.add_parser("export", help="export a bag to CSV: one file per topic, its fields as columns "
                                          "(a message array field in a file of its own), and trajectory.csv")
    export.add_argument("bag")
    export.add_argument("--csv", action="store_true", required=True, help="CSV output (the only format)")
    export.add_argument("--out", default=None, help="output folder (default: <bag>_csv)")
    export.add_argument("--topics", nargs="*", default=None, help="only these topics")
    export.add_argument("--namespace", default="", help="namespace of the car for trajectory.csv")
    recover = sub.add_parser("recover", help="rebuild a bag whose recorder was killed")
    recover.add_argument("bag")
    recover.add_argument("--no-backup", action="store_true",
                         help="do not keep the damaged file as <file>.truncated")


def run(args: argparse.Namespace) -> int:
    if args.bag_command == "info":
        from car_bag.info import bag_info, format_info
        print(format_info(bag_info(args.bag)))
        return 0
    if args.bag_command == "export":
        from car_bag.export import export_csv
        bag = Path(args.bag)
        out = Path(args.out) if args.out else bag.with_name(bag.stem + "_csv")
        for path in export_csv(bag, out, args.topics, args.namespace):
            print(path)
        return 0
    if args.bag_command == "recover":
        from car_bag.recover import recover_bag
        results = recover_bag(args.bag, keep_original=not args.no_backup)
        for result in results:
            print(result.note())
        return 0
    raise ValueError(f"unknown bag action {args.bag_command!r}")
