#!/usr/bin/env bash
# Deploy sai to a robot computer over ssh (docs/deployment.md):
#   scripts/deploy.sh HOST [--arch amd64|arm64] [--packages DIR] [--no-host] [--dry-run]
#
#   1. take the .deb packages from DIR (default: build them with scripts/package.sh --arch ARCH)
#   2. copy them to HOST:/tmp/sai-deploy (scp) and install them with apt-get (dependencies too)
#   3. run sai-rt-check on HOST; on a failed check print what to fix and stop: nothing enabled
#   4. enable and start sai-rt.service (and sai-host.service unless --no-host)
#
#   HOST        an ssh destination (user@robot, or a Host of ~/.ssh/config); sudo there must work
#   --arch      the robot computer's Debian architecture (default: this machine's)
#   --dry-run   print the commands, run none of them (and build nothing)
# Env: SSH (default ssh), SCP (default scp), SAI_DEPLOY_DIR (default /tmp/sai-deploy).
set -euo pipefail
cd "$(dirname "$0")/.."

usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "deploy.sh: $1" >&2; exit "${2:-1}"; }

HOST="" ARCH=$(dpkg --print-architecture 2>/dev/null || echo amd64) PKG_DIR="" WITH_HOST=1 DRY=0
while [ $# -gt 0 ]; do
  case "$1" in
    --arch) [ $# -ge 2 ] || die "--arch needs amd64 or arm64" 2; ARCH=$2; shift 2 ;;
    --packages) [ $# -ge 2 ] || die "--packages needs a folder of .deb files" 2; PKG_DIR=$2; shift 2 ;;
    --no-host) WITH_HOST=0; shift ;;
    --dry-run) DRY=1; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" 2 ;;
    *) [ -z "$HOST" ] || die "one HOST only (got '$HOST' and '$1')" 2; HOST=$1; shift ;;
  esac
done
[ -n "$HOST" ] || { usage >&2; die "HOST is required, e.g. scripts/deploy.sh sai@robot --arch arm64" 2; }
case "$ARCH" in amd64|arm64) ;; *) die "--arch '$ARCH': use amd64 or arm64" 2 ;; esac
SSH=${SSH:-ssh}
SCP=${SCP:-scp}
REMOTE_DIR=${SAI_DEPLOY_DIR:-/tmp/sai-deploy}

show() { printf '+'; printf ' %q' "$@"; printf '\n'; }
run() { show "$@"; [ "$DRY" = 1 ] || "$@"; }

# 1. Packages.
BUILD_PKGS=0
if [ -z "$PKG_DIR" ]; then
  PKG_DIR=dist
  BUILD_PKGS=1
  run bash scripts/package.sh --arch "$ARCH" --out "$PKG_DIR"
fi
wanted=(sai-common sai-rt)
[ "$WITH_HOST" = 1 ] && wanted+=(sai-host)
debs=()
for name in "${wanted[@]}"; do
  want_arch=$ARCH
  [ "$name" = sai-common ] && want_arch=all
  found=$(ls -1 "$PKG_DIR/${name}_"*"_${want_arch}.deb" 2>/dev/null | sort -V | tail -n 1 || true)
  if [ -z "$found" ]; then
    if [ "$DRY" = 1 ] && [ "$BUILD_PKGS" = 1 ]; then
      found="$PKG_DIR/${name}_VERSION_${want_arch}.deb"  # what package.sh would write
    elif [ "$name" = sai-host ] && [ "$ARCH" != "$(dpkg --print-architecture 2>/dev/null)" ]; then
      die "no ${name}_*_${want_arch}.deb in $PKG_DIR: cross builds package sai-rt only; pass --no-host (run sai-host on a base station) or build sai-host natively on the robot"
    else
      die "no ${name}_*_${want_arch}.deb in $PKG_DIR: run scripts/package.sh --arch $ARCH --out $PKG_DIR, or pass --packages DIR"
    fi
  fi
  debs+=("$found")
done

# 2. Copy and install.
remote_debs=()
for d in "${debs[@]}"; do remote_debs+=("$REMOTE_DIR/$(basename "$d")"); done
run "$SSH" "$HOST" mkdir -p "$REMOTE_DIR"
run "$SCP" "${debs[@]}" "$HOST:$REMOTE_DIR/"
run "$SSH" "$HOST" sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y "${remote_debs[@]}"

# 3. Pre-flight on the robot computer.
show "$SSH" "$HOST" sai-rt-check
if [ "$DRY" = 1 ]; then
  echo "(dry run: on a failed check the services are not enabled and the fixes are printed)"
  rc=0
else
  set +e
  "$SSH" "$HOST" sai-rt-check
  rc=$?
  set -e
fi
if [ "$rc" -ne 0 ]; then
  cat >&2 <<MSG

deploy.sh: sai-rt-check failed on $HOST (exit $rc): the packages are installed, the services are
NOT enabled. Apply the fix shown for each 'fail' line above on $HOST (kernel and boot options
need a reboot; service limits: sudo systemctl edit sai-rt; settings: /etc/sai/sai-rt.env), then:
  $SSH $HOST sai-rt-check
  $SSH $HOST sudo systemctl enable --now sai-rt.service$([ "$WITH_HOST" = 1 ] && echo " sai-host.service")
(docs/deployment.md, "When a check fails")
MSG
  exit 1
fi

# 4. Services.
units=(sai-rt.service)
[ "$WITH_HOST" = 1 ] && units+=(sai-host.service)
run "$SSH" "$HOST" sudo systemctl enable --now "${units[@]}"
run "$SSH" "$HOST" systemctl --no-pager status "${units[@]}"
echo "deploy.sh: $HOST runs ${units[*]} ($(basename "${debs[1]}"))"
