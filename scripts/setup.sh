#!/usr/bin/env bash
# One-time (idempotent) setup for a fresh machine, sourced by scripts/run.sh, scripts/test.sh and
# .ci/run. Installs what the build and tests need and exports the environment tch expects.
# Caches (the torch venv, the cargo target dir) live under ~/.cache/dexfly and are reused when
# present; everything still works when they are absent.
set -euo pipefail

DEXFLY_CACHE="${DEXFLY_CACHE:-$HOME/.cache/dexfly}"
DEXFLY_VENV="${DEXFLY_VENV:-$DEXFLY_CACHE/venv}"
TORCH_VERSION="2.13.0" # tch 0.26 requires exactly this libtorch
mkdir -p "$DEXFLY_CACHE"

log() { echo "[setup] $*" >&2; }

if [ ! -x "$DEXFLY_VENV/bin/python" ]; then
  log "creating venv $DEXFLY_VENV"
  python3 -m venv "$DEXFLY_VENV"
fi
VPY="$DEXFLY_VENV/bin/python"

if ! "$VPY" -c "import torch, sys; sys.exit(0 if torch.__version__.startswith('$TORCH_VERSION') else 1)" 2>/dev/null; then
  log "installing torch==$TORCH_VERSION (about 1.5 min, 4.7 GB)"
  "$VPY" -m pip install --quiet --disable-pip-version-check "torch==$TORCH_VERSION"
fi

# Python test clients (official MCAP reader, pytest) and MuJoCo (the MJCF the simulator writes
# is loaded by the tests; `dexfly bench sim --against mujoco` times it).
PY_TEST_PKGS=(pytest "mcap==1.2.*" "mcap-protobuf-support==0.5.*" "mujoco==4.2.0")
if ! "$VPY" -c "import pytest, mcap, mcap_protobuf, mujoco" 2>/dev/null; then
  log "installing python test clients: ${PY_TEST_PKGS[*]}"
  "$VPY" -m pip install --quiet --disable-pip-version-check "${PY_TEST_PKGS[@]}"
fi

# OpenAPI conformance (tests/python/test_openapi_conformance.py): schemathesis generates requests
# from the served document. Pinned: its checks and generation change between releases.
SCHEMATHESIS_VERSION="4.32.5"
if ! "$VPY" -c "import importlib.metadata as m, sys; sys.exit(m.version('schemathesis') != '$SCHEMATHESIS_VERSION')" 2>/dev/null; then
  log "installing schemathesis==$SCHEMATHESIS_VERSION (OpenAPI conformance test)"
  "$VPY" -m pip install --quiet --disable-pip-version-check "schemathesis==$SCHEMATHESIS_VERSION"
fi

# Dataset exports (dexfly-export): the hdf5-metno crate links Debian's libhdf5.
if ! dpkg -s libhdf5-dev >/dev/null 2>&1; then
  log "installing libhdf5-dev (HDF5 export)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libhdf5-dev >/dev/null
fi

# The store suite and the service's end-to-end tests run on PostgreSQL too (issue 23): Debian's
# PostgreSQL 15, in a throw-away cluster that scripts/pg.sh starts for the tests.
if ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
  log "installing postgresql-15 (the store and service tests on PostgreSQL)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  # The package's own cluster is not needed: the tests make theirs.
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq postgresql-15 >/dev/null
  $SUDO pg_dropcluster --stop 15 main >/dev/null 2>&1 || true
fi

# The object store's tests and bench on S3 (issue 23): moto's S3-compatible server, pinned, in its
# own venv (its boto and flask stay out of the others); scripts/s3.sh runs it on a loopback port.
MOTO_VERSION="5.2.7"
DEXFLY_S3_VENV="${DEXFLY_S3_VENV:-$DEXFLY_CACHE/venv-s3}"
S3_VENV="$DEXFLY_S3_VENV"
if ! "$S3_VENV/bin/python" -c "import importlib.metadata as m, sys, moto.server; sys.exit(m.version('moto') != '$MOTO_VERSION')" 2>/dev/null; then
  log "installing moto[server]==$MOTO_VERSION into $S3_VENV (S3 on loopback for the object-store tests)"
  python3 -m venv "$S3_VENV"
  "$S3_VENV/bin/python" -m pip install --quiet --disable-pip-version-check "moto[server]==$MOTO_VERSION"
fi
export DEXFLY_S3_PYTHON="$S3_VENV/bin/python"

# Dashboard browser tests: Debian's Chromium (playwright's own browser download cannot work
# here) driven by playwright-core from npm, pinned by tests/browser/package-lock.json.
if [ ! -x /usr/bin/chromium ]; then
  log "installing chromium (dashboard browser tests)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi
BROWSER_TESTS="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/tests/browser"
if ! cmp -s "$BROWSER_TESTS/package-lock.json" "$BROWSER_TESTS/node_modules/.package-lock.json.installed" 2>/dev/null; then
  log "installing browser test clients (npm ci --prefix tests/browser)"
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --prefix "$BROWSER_TESTS" --no-audit --no-fund --loglevel=error >/dev/null
  cp "$BROWSER_TESTS/package-lock.json" "$BROWSER_TESTS/node_modules/.package-lock.json.installed"
fi

# Export tests load what we write with the readers users train with: h5py (robomimic) and lerobot.
# lerobot 0.4.x reads dataset format v3.0 but pins torch<2.11 in its metadata, so a plain
# `pip install lerobot` next to torch 2.13 resolves to lerobot 0.3.2, which only reads v2.1. Its
# dataset code runs on torch 2.13: install it without deps, plus what LeRobotDataset imports.
LEROBOT_VERSION="0.4.4"
PY_EXPORT_PKGS=(h5py "datasets>=4,<5" "huggingface-hub<0.36" pandas pyarrow pillow "av>=15,<16"
  "torchvision==0.28.*" "draccus==0.10.0" jsonlines "accelerate>=1.10,<2")
if ! "$VPY" - <<PYEOF 2>/dev/null; then
import importlib.metadata as m
assert m.version("lerobot") == "$LEROBOT_VERSION"
for p in ["h5py", "datasets", "huggingface-hub", "pandas", "pyarrow", "pillow", "av", "torchvision",
          "draccus", "jsonlines", "accelerate"]:
    m.version(p)
PYEOF
  log "installing python export readers: lerobot==$LEROBOT_VERSION (no deps) ${PY_EXPORT_PKGS[*]}"
  "$VPY" -m pip install --quiet --disable-pip-version-check -c <(echo "torch==$TORCH_VERSION") \
    "${PY_EXPORT_PKGS[@]}"
  "$VPY" -m pip install --quiet --disable-pip-version-check --no-deps "lerobot==$LEROBOT_VERSION"
fi

# The current lerobot release (issue 24) reads our LeRobot export too. It needs Python >= 3.12
# and its own torch, so it lives in a venv of its own (pyenv's 3.12 on these machines), used only
# by the export tests through tests/python/lerobot_check.py ($DEXFLY_LEROBOT_PYTHON).
LEROBOT_CURRENT_VERSION="0.7.1"
DEXFLY_LEROBOT_VENV="${DEXFLY_LEROBOT_VENV:-$DEXFLY_CACHE/venv-lerobot}"
if ! "$DEXFLY_LEROBOT_VENV/bin/python" - <<PYEOF 2>/dev/null; then
import importlib.metadata as m
assert m.version("lerobot") == "$LEROBOT_CURRENT_VERSION"
m.version("datasets")
PYEOF
  PY312=""
  for c in python3.13 python3.12 "$HOME"/.pyenv/versions/3.13*/bin/python "$HOME"/.pyenv/versions/3.12*/bin/python; do
    if command -v "$c" >/dev/null 2>&1 && "$c" -c 'import sys; sys.exit(sys.version_info < (3, 12))' 2>/dev/null; then
      PY312="$c"
      break
    fi
  done
  if [ -z "$PY312" ]; then
    log "no Python >= 3.12 found: the current lerobot ($LEROBOT_CURRENT_VERSION) cannot be installed"
    exit 1
  fi
  log "installing lerobot[dataset]==$LEROBOT_CURRENT_VERSION into $DEXFLY_LEROBOT_VENV ($PY312; about 2.5 min, 5.7 GB)"
  rm -rf "$DEXFLY_LEROBOT_VENV"
  "$PY312" -m venv "$DEXFLY_LEROBOT_VENV"
  "$DEXFLY_LEROBOT_VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "lerobot[dataset]==$LEROBOT_CURRENT_VERSION"
fi
export DEXFLY_LEROBOT_PYTHON="$DEXFLY_LEROBOT_VENV/bin/python"

# The Python client (clients/python, issue 24): its generated half is made by
# openapi-python-client, whose output depends on its version and its ruff's, both pinned; its
# tests run in this venv (httpx < 0.29 as the generated code asks; the main venv has 0.29).
OPENAPI_CLIENT_VERSION="0.29.1"
RUFF_VERSION="0.17.8"
DEXFLY_CLIENT_VENV="${DEXFLY_CLIENT_VENV:-$DEXFLY_CACHE/venv-client}"
if ! "$DEXFLY_CLIENT_VENV/bin/python" - <<PYEOF 2>/dev/null; then
import importlib.metadata as m
assert m.version("openapi-python-client") == "$OPENAPI_CLIENT_VERSION"
assert m.version("ruff") == "$RUFF_VERSION"
for p in ["pytest", "httpx", "attrs", "python-dateutil"]:
    m.version(p)
PYEOF
  log "installing openapi-python-client==$OPENAPI_CLIENT_VERSION into $DEXFLY_CLIENT_VENV (Python client)"
  rm -rf "$DEXFLY_CLIENT_VENV"
  python3 -m venv "$DEXFLY_CLIENT_VENV"
  "$DEXFLY_CLIENT_VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "openapi-python-client==$OPENAPI_CLIENT_VERSION" "ruff==$RUFF_VERSION" pytest "python-dateutil>=2.8"
fi
export DEXFLY_CLIENT_VENV
export DEXFLY_CLIENT_PYTHON="$DEXFLY_CLIENT_VENV/bin/python"

TORCH_LIB="$("$VPY" -c 'import os, torch; print(os.path.join(os.path.dirname(torch.__file__), "lib"))')"
export PATH="$DEXFLY_VENV/bin:$PATH"
export LIBTORCH_USE_PYTORCH=1
export LIBTORCH_BYPASS_VERSION_CHECK="${LIBTORCH_BYPASS_VERSION_CHECK:-0}"
# Binaries get an rpath from build.rs in the tch crates; this covers test harnesses too.
export LD_LIBRARY_PATH="$TORCH_LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$DEXFLY_CACHE/target}"
export DEXFLY_PYTHON="$VPY"

# A full disk fails the link step (stop 2's CI did exactly that). The target dir is a cache, but
# a cold build of it is an hour on 2 cores and needs ~10 GiB, where rebuilding a changed checkout
# on a warm one writes 3-5 GiB: so below 20 GiB free drop only the incremental state, and the
# whole dir only when even a warm rebuild would not fit (stop 30's CI lost its cache to a 20 GiB
# rule while 10+ GiB were free, and then ran out of time).
free_gib() { df -Pk "$1" | awk 'NR==2 {print int($4 / 1048576)}'; }
mkdir -p "$CARGO_TARGET_DIR"
if [ "$(free_gib "$CARGO_TARGET_DIR")" -lt 20 ]; then
  log "less than 20 GiB free: removing incremental build state under $CARGO_TARGET_DIR"
  rm -rf "$CARGO_TARGET_DIR"/*/incremental
  if [ "$(free_gib "$CARGO_TARGET_DIR")" -lt 6 ]; then
    log "less than 6 GiB free: removing the whole target dir (the build starts clean)"
    rm -rf "${CARGO_TARGET_DIR:?}"/*
  fi
  log "$(free_gib "$CARGO_TARGET_DIR") GiB free for the build"
fi
# CI builds each commit once: incremental state only costs disk there.
if [ -n "${CI:-}" ]; then export CARGO_INCREMENTAL=0; fi
log "ready: torch lib $TORCH_LIB, target dir $CARGO_TARGET_DIR"
