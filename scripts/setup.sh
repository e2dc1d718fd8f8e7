#!/usr/bin/env bash
# Create or update the project's virtual environment (.venv) with Python >= 3.12.
#   bash scripts/setup.sh          # the package and its runtime dependencies (DVC included)
#   bash scripts/setup.sh --test   # also the test extra (pytest, selenium, ray) and, as root on
#                                  # Debian, chromium + chromedriver for the report's browser test
# Idempotent: when pyproject.toml has not changed since the last install it only checks and exits.
set -euo pipefail
cd "$(dirname "$0")/.."
want_test=0
for arg in "$@"; do
  case "$arg" in
    --test) want_test=1 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done

is_py312() { "$1" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1; }

find_python() {
  local candidate
  for candidate in "${BCNAV_PYTHON:-}" python3.12 python3.13 python3; do
    [ -n "$candidate" ] || continue
    if command -v "$candidate" >/dev/null 2>&1 && is_py312 "$(command -v "$candidate")"; then
      command -v "$candidate"; return 0
    fi
  done
  local pyenv_root="${PYENV_ROOT:-$HOME/.pyenv}"
  if command -v pyenv >/dev/null 2>&1; then pyenv_root="$(pyenv root)"; fi
  for candidate in $(ls -d "$pyenv_root"/versions/3.1[2-9]* 2>/dev/null | sort -V); do
    if [ -x "$candidate/bin/python" ] && is_py312 "$candidate/bin/python"; then
      echo "$candidate/bin/python"; return 0
    fi
  done
  return 1
}

venv=.venv
if [ ! -x "$venv/bin/python" ] || ! is_py312 "$venv/bin/python"; then
  python="$(find_python)" || { echo "setup.sh: Python >= 3.12 not found on PATH or under pyenv; set BCNAV_PYTHON" >&2; exit 1; }
  echo "setup.sh: creating $venv with $python"
  rm -rf "$venv"
  "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade pip wheel setuptools >"$venv/pip-upgrade.log" 2>&1 \
    || { cat "$venv/pip-upgrade.log" >&2; exit 1; }
fi

extras=""
[ "$want_test" = 1 ] && extras="[test]"
stamp="$venv/.bcnav-installed${extras:+-test}"
digest="$(cat pyproject.toml | sha256sum | cut -d' ' -f1)"
installed_for() { [ -f "$1" ] && [ "$(cat "$1")" = "$digest" ]; }
# the test install includes the plain one
if { ! installed_for "$stamp" && ! { [ -z "$extras" ] && installed_for "$venv/.bcnav-installed-test"; }; } \
   || ! "$venv/bin/python" -c 'import bcnav_pipeline' 2>/dev/null; then
  echo "setup.sh: installing bcnav$extras (pybullet builds from source on Python 3.12 the first time: ~7 min)"
  log="$venv/pip-install.log"
  if ! "$venv/bin/python" -m pip install -e ".$extras" >"$log" 2>&1; then
    tail -n 30 "$log" >&2; echo "setup.sh: pip install failed; full log in $log" >&2; exit 1
  fi
  { "$venv/bin/python" -c 'import bcnav_pipeline, pybullet, lerobot, torch, dvc' >/dev/null 2>&1 \
    && [ -x "$venv/bin/dvc" ]; } || { echo "setup.sh: the install did not complete" >&2; exit 1; }
  echo "$digest" > "$stamp"
fi

# Debian packages the tests use: chromium + chromedriver (the report's browser test), Xvfb (the
# teleop GUI test). Missing ones make those tests skip with the reason.
if [ "$want_test" = 1 ] && { ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1 || ! command -v Xvfb >/dev/null 2>&1; }; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "setup.sh: installing Debian chromium, chromium-driver and xvfb for the browser and GUI tests"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver xvfb >/dev/null) \
      || echo "setup.sh: could not install them; the browser and GUI tests will be skipped" >&2
  else
    echo "setup.sh: chromium/chromedriver/Xvfb missing and not installable here; those tests will be skipped" >&2
  fi
fi
echo "setup.sh: ready ($("$venv/bin/python" --version))"
