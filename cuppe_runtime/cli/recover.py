"""``cuppe recover``: a log whose recorder was killed, made whole."""

from __future__ import annotations

import argparse
import os

from cuppe_runtime.cli._args import check_output
from cuppe_runtime.errors import CuppeError

SUMMARY = "make a log whose recorder was killed a valid, indexed MCAP file"
DESCRIPTION = """\
Read a broken MCAP log front to back and write every complete record (schemas, channels,
messages, attachments, metadata; chunk CRCs checked) up to the first one that is cut short or
damaged into a new, indexed file. The new file has a metadata record cuppe.recover saying how much
was read and why reading stopped. The recorder ends a chunk at least every second, so a killed
recorder's log loses at most its last second. A whole log is copied unchanged in content."""
EPILOG = """\
example:
  cuppe recover runs/killed.mcap -o runs/killed-fixed.mcap && cuppe info runs/killed-fixed.mcap
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="BROKEN.mcap", help="the log to recover")
    p.add_argument("-o", "--output", required=True, metavar="FIXED.mcap", help="the new file")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.logs import open_log
    from cuppe_runtime.recover import recover_file

    check_output(args.output, args.force)
    open_log(args.log).close()  # missing or a directory: say so before making the output
    if os.path.exists(args.output) and os.path.samefile(args.log, args.output):
        raise CuppeError(f"{args.output}: is the log being recovered; write the recovered log elsewhere")
    st = recover_file(args.log, args.output, force=args.force)
    lost = st.bytes_total - st.bytes_read
    if st.complete:
        how = "the log was whole"
    elif lost == 0:
        how = st.stopped_by
    else:
        how = f"dropped the last {lost} byte{'' if lost == 1 else 's'}: {st.stopped_by}"
    print(
        f"recovered {st.messages} messages on {st.channels} channel{'' if st.channels == 1 else 's'} "
        f"to {args.output}; {how}",
        flush=True,
    )
    return 0
