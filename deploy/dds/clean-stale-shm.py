#!/usr/bin/env python3
"""Removes Fast DDS shared-memory files left in /dev/shm by processes that died.

Fast DDS's shared-memory transport keeps, per listening port, a segment
`fastrtps_port<N>`, lock files `fastrtps_port<N>_el` / `_sl` and a named mutex
`sem.fastrtps_port<N>_mutex`, and per participant a segment `fastrtps_<16 hex>` with
its lock `_el`. A SIGKILLed process leaves them behind. `fastdds shm clean` removes those
whose lock file is not locked, but not a port whose lock files are already gone, nor a
mutex whose port is gone; a new participant that reopens such a port (same domain and
participant id: same port number) can then wait forever on the dead process's mutex. We saw
a terrain-planner spin at 100 % CPU in Fast DDS's shm_open with 416 such files in /dev/shm
and send no heartbeats.

A port's or participant segment's files are stale, and removed together, when no running
process maps or holds open any of them (read from /proc/*/maps and /proc/*/fd) and none of
its lock files is locked. Run it before starting services (deploy/run-tests.sh, deploy/run-demo.sh and
terrain-launch do). Files created in the same instant by a starting process could be
mistaken for stale, so do not run it while participants are being created.

    deploy/dds/clean-stale-shm.py [--dry-run] [--dir /dev/shm] [--quiet]
Exit code 0, also when there was nothing to remove or the directory does not exist.
"""

import argparse
import fcntl
import os
import re
import sys

FASTDDS_FILE = re.compile(r"^(sem\.)?fastrtps_(port\d{1,5}|[0-9a-f]{16})(_el|_sl|_mutex)?$")


def files_in_use(shm_dir):
    """Paths under shm_dir that some process maps or holds open."""
    prefix = os.path.realpath(shm_dir) + "/"
    used = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/maps", encoding="utf-8", errors="replace") as maps:
                for line in maps:
                    path = line.rstrip("\n").split(None, 5)
                    if len(path) == 6 and path[5].startswith(prefix):
                        used.add(path[5].replace(" (deleted)", ""))
        except OSError:
            pass
        try:
            fd_dir = f"/proc/{pid}/fd"
            for fd in os.listdir(fd_dir):
                try:
                    target = os.readlink(f"{fd_dir}/{fd}")
                except OSError:
                    continue
                if target.startswith(prefix):
                    used.add(target)
        except OSError:
            pass
    return used


def is_locked(path):
    """True when another process holds a flock on path (Fast DDS's lock files)."""
    try:
        with open(path, "ab") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(handle, fcntl.LOCK_UN)
            return False
    except OSError:
        return False


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dir", default="/dev/shm", help="shared-memory directory (default /dev/shm)")
    parser.add_argument("--dry-run", action="store_true", help="list the stale files, remove nothing")
    parser.add_argument("--quiet", action="store_true", help="print nothing when nothing was removed")
    args = parser.parse_args()
    if not os.path.isdir(args.dir):
        return 0
    root = os.path.realpath(args.dir)
    candidates = sorted(name for name in os.listdir(root) if FASTDDS_FILE.match(name))
    used = files_in_use(root)
    # A port's or segment's files (segment, _el, _sl, sem.*_mutex) go together: the named mutex
    # is opened only while a port is being opened, so it is in use exactly while its port is.
    groups = {}
    for name in candidates:
        groups.setdefault(FASTDDS_FILE.match(name).group(2), []).append(os.path.join(root, name))
    stale = []
    kept = 0
    for base, paths in groups.items():
        in_use = any(path in used or ((path.endswith("_el") or path.endswith("_sl")) and is_locked(path))
                     for path in paths)
        if in_use:
            kept += len(paths)
        else:
            stale.extend(paths)
    removed = 0
    for path in stale:
        if args.dry_run:
            print(f"stale: {path}")
            continue
        try:
            os.remove(path)
            removed += 1
        except FileNotFoundError:
            pass
        except OSError as error:
            print(f"clean-stale-shm: cannot remove {path}: {error}", file=sys.stderr)
    if not args.quiet or stale:
        verb = "would remove" if args.dry_run else "removed"
        count = len(stale) if args.dry_run else removed
        print(f"clean-stale-shm: {verb} {count} stale Fast DDS shared-memory files in {root}, "
              f"{kept} in use")
    return 0


if __name__ == "__main__":
    sys.exit(main())
