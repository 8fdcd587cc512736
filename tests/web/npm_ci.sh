#!/bin/sh
# web_npm_ci: installs the console's pinned npm packages (web/package-lock.json) into DIR, the
# build tree's copy of web/, unless that exact lock file is already installed there.
# usage: npm_ci.sh DIR      exit 0 done (or SAI_SKIP_WEB=1), 1 failed
DIR=$1
if [ "${SAI_SKIP_WEB:-0}" = 1 ]; then echo "web_npm_ci: SAI_SKIP_WEB=1: not installing"; exit 0; fi
if ! command -v npm >/dev/null 2>&1; then
  echo "FAIL: npm is not installed: run scripts/setup.sh (Debian: apt-get install nodejs npm)"; exit 1
fi
cd "$DIR" || exit 1
if cmp -s package-lock.json node_modules/.sai-installed-lock; then
  echo "web_npm_ci: the packages of package-lock.json are installed in $DIR/node_modules"; exit 0
fi
if ! npm ci --ignore-scripts --no-audit --no-fund; then
  echo "FAIL: npm ci failed in $DIR (it needs the npm registry, or npm's cache, once); run: cd $DIR && npm ci"
  exit 1
fi
cp package-lock.json node_modules/.sai-installed-lock
