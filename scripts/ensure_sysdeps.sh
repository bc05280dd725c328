#!/usr/bin/env bash
# open3d needs the system library libusb-1.0 (Debian package libusb-1.0-0). Install it when we can
# (root with apt-get); otherwise say exactly what to run.
set -u
if ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then exit 0; fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "installing libusb-1.0-0 (needed by open3d)"
  (apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libusb-1.0-0 >/dev/null; }) && exit 0
fi
echo "fmlog: open3d needs the system library libusb-1.0-0; run: sudo apt-get install -y libusb-1.0-0" >&2
exit 1
