"""``cuppe recover``: a log whose recorder was killed, made whole."""

from __future__ import annotations

import argparse
import os
import tempfile

from cuppe_runtime.cli._args import check_output
from cuppe_runtime.errors import CuppeError, OutputExistsError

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
    from cuppe_runtime.recover import recover
    from cuppe_runtime.replay import open_log

    check_output(args.output, args.force)
    open_log(args.log).close()  # missing or a directory: say so before making the output
    if os.path.exists(args.output) and os.path.samefile(args.log, args.output):
        raise CuppeError(f"{args.output}: is the log being recovered; write the recovered log elsewhere")
    # Written beside the output and renamed into place at the end: a failure (not an MCAP file, a
    # full disk, a signal) never leaves a half file, nor costs an existing one given with --force.
    folder = os.path.dirname(os.path.abspath(args.output))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".recover-", suffix=".mcap", dir=folder)
    except OSError as exc:
        raise CuppeError(f"{args.output}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as out:
            st = recover(args.log, out)
        if not args.force and os.path.exists(args.output):
            raise OutputExistsError(args.output)
        os.replace(tmp, args.output)
    except OSError as exc:
        raise CuppeError(f"{args.output}: cannot write: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    lost = st.bytes_total - st.bytes_read
    if st.complete:
        how = "the log was whole"
    elif lost == 0:
        how = f"the log ended after a complete record, without its summary ({st.stopped_by})"
    else:
        how = f"dropped the last {lost} bytes ({st.stopped_by})"
    print(f"recovered {st.messages} messages on {st.channels} channel{'' if st.channels == 1 else 's'} to {args.output}; {how}", flush=True)
    return 0
