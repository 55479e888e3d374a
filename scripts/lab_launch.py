#!/usr/bin/env python3
"""Starts lab.launch for the cameras a cameras.yaml lists, so a lab of any size is set up by
editing only that file: every top-level block is a camera (its namespace), in file order, and an
optional `host:` in a block runs that camera's ingest and detection on that host.

  rosrun multicam_localization lab_launch.py [--cameras FILE] [--print] [roslaunch args ...]

FILE defaults to the package's config/cameras.yaml. The roslaunch args go to lab.launch as they
are (e.g. calibrate_on_start:=true camera_host_user:=lab). --print prints the roslaunch command
instead of running it.
"""
import argparse
import os
import re
import shlex
import sys

import rospkg
import yaml

NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def camera_entries(cameras_file):
    """The lab.launch camera_names entries (NAME or NAME@HOST) of a cameras.yaml, in file order.
    Raises ValueError saying what is wrong with the file."""
    with open(cameras_file) as f:
        blocks = yaml.safe_load(f)
    if not isinstance(blocks, dict) or not blocks:
        raise ValueError("%s: expected one block per camera (name: {mjpeg_camera: {url: ...}}), found none"
                         % cameras_file)
    entries = []
    for name, block in blocks.items():
        if not isinstance(name, str) or not NAME.match(name):
            raise ValueError("%s: camera '%s' is not a usable ROS namespace (a letter, then letters, digits, _)"
                             % (cameras_file, name))
        if not isinstance(block, dict) or not isinstance(block.get("mjpeg_camera"), dict):
            raise ValueError("%s: camera '%s' has no mjpeg_camera block (its url, camera_info_url, ...)"
                             % (cameras_file, name))
        host = block.get("host", "")
        if host in ("", None):
            entries.append(name)
        elif isinstance(host, str) and re.match(r"^[A-Za-z0-9_.:-]+$", host):
            entries.append(name + "@" + host)
        else:
            raise ValueError("%s: camera '%s' has host '%s': give a host name or address" % (cameras_file, name, host))
    return entries


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cameras", default=os.path.join(rospkg.RosPack().get_path("multicam_localization"),
                                                          "config", "cameras.yaml"))
    parser.add_argument("--print", action="store_true", dest="print_only")
    args, roslaunch_args = parser.parse_known_args(argv)
    try:
        entries = camera_entries(args.cameras)
    except (OSError, ValueError, yaml.YAMLError) as e:
        print("lab_launch.py: %s" % e, file=sys.stderr)
        return 2
    command = ["roslaunch", "multicam_localization", "lab.launch", "cameras:=" + os.path.abspath(args.cameras),
               "camera_names:=" + " ".join(entries)] + roslaunch_args
    if args.print_only:
        print(" ".join(shlex.quote(c) for c in command))
        return 0
    print("lab_launch.py: %d cameras from %s: %s" % (len(entries), args.cameras, " ".join(entries)), file=sys.stderr)
    os.execvp(command[0], command)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
