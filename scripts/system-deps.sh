#!/usr/bin/env bash
# Install the Debian packages hydroarm needs at run time, when they are missing:
#   libosmesa6  headless OpenGL for MUJOCO_GL=osmesa rendering
#   ffmpeg      the encoder mediapy calls to write MP4 videos
# As root this runs apt-get; otherwise it names what to install and fails.
set -euo pipefail

missing=()
if ! ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; then missing+=(libosmesa6); fi
if ! command -v ffmpeg >/dev/null 2>&1; then missing+=(ffmpeg); fi
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "system-deps: installing ${missing[*]} with apt-get"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "system-deps: missing Debian package(s): ${missing[*]}" >&2
  echo "system-deps: install them as root: apt-get install ${missing[*]}" >&2
  exit 1
fi
