#!/usr/bin/env bash
# An S3-compatible server on a loopback port for the tests and the object-store bench (issue 23):
# moto's server (pinned in scripts/setup.sh, its own venv), in memory, thrown away at the end.
# Sourced:
#   source scripts/s3.sh && s3_start   # exports DEXFLY_TEST_S3=http://127.0.0.1:PORT, a bucket
#                                      # DEXFLY_TEST_S3_BUCKET and test credentials (AWS_*)
#   s3_stop
s3_start() {
  local py="${DEXFLY_S3_PYTHON:-$HOME/.cache/dexfly/venv-s3/bin/python}" port i
  if [ ! -x "$py" ] || ! "$py" -c "import moto.server" 2>/dev/null; then
    echo "s3.sh: moto is not installed (scripts/setup.sh installs it into ~/.cache/dexfly/venv-s3)" >&2
    return 1
  fi
  port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
  DEXFLY_S3_LOG="$(mktemp /tmp/dexfly-s3.XXXXXX.log)"
  "$py" -m moto.server -H 127.0.0.1 -p "$port" >"$DEXFLY_S3_LOG" 2>&1 &
  DEXFLY_S3_PID=$!
  for i in $(seq 1 100); do
    if curl -sf -o /dev/null "http://127.0.0.1:$port/moto-api/"; then break; fi
    sleep 0.1
  done
  export AWS_ACCESS_KEY_ID=dexfly-test AWS_SECRET_ACCESS_KEY=dexfly-test AWS_DEFAULT_REGION=us-east-1
  export DEXFLY_TEST_S3="http://127.0.0.1:$port" DEXFLY_TEST_S3_BUCKET=dexfly-test
  export DEXFLY_S3_PID DEXFLY_S3_LOG
  if ! curl -sf -o /dev/null -X PUT "$DEXFLY_TEST_S3/$DEXFLY_TEST_S3_BUCKET"; then
    echo "s3.sh: the S3 server did not come up (log: $DEXFLY_S3_LOG)" >&2
    cat "$DEXFLY_S3_LOG" >&2
    return 1
  fi
  echo "s3.sh: S3 (moto) at $DEXFLY_TEST_S3, bucket $DEXFLY_TEST_S3_BUCKET" >&2
}

s3_stop() {
  [ -n "${DEXFLY_S3_PID:-}" ] && kill "$DEXFLY_S3_PID" 2>/dev/null && wait "$DEXFLY_S3_PID" 2>/dev/null
  [ -n "${DEXFLY_S3_LOG:-}" ] && rm -f "$DEXFLY_S3_LOG"
  return 0
}
