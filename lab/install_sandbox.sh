#!/usr/bin/env sh
# Install bubblewrap, the sandbox `exercises.py grade` runs students' code in, where it is missing
# (lab/sandbox.py; without it the grade falls back on util-linux's unshare). Needs root or sudo.
set -eu
command -v bwrap >/dev/null 2>&1 && exit 0
if [ "$(id -u)" = 0 ]; then run=""; elif command -v sudo >/dev/null 2>&1; then run="sudo -n"; else
  echo "install_sandbox: not root and no sudo: install bubblewrap yourself" >&2; exit 1
fi
if command -v apt-get >/dev/null 2>&1; then
  $run apt-get install -y -qq bubblewrap >/dev/null 2>&1 || { $run apt-get update -qq && $run apt-get install -y -qq bubblewrap; }
elif command -v dnf >/dev/null 2>&1; then $run dnf install -y -q bubblewrap
elif command -v pacman >/dev/null 2>&1; then $run pacman -S --noconfirm bubblewrap
elif command -v zypper >/dev/null 2>&1; then $run zypper --non-interactive install bubblewrap
else echo "install_sandbox: no apt-get, dnf, pacman or zypper: install bubblewrap yourself" >&2; exit 1
fi
bwrap --version
