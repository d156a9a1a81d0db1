#!/usr/bin/env bash
# Creates the two virtual environments the project runs in, each with the pip bpy module:
#   .venv        Python 3.13 + bpy 5.3 (generator, add-on, renders, tests)
#   .venv-bpy45  Python 3.11 + bpy 4.5 LTS (the tests marked bpy45)
# Idempotent: a stamp file per environment records what was installed.
set -euo pipefail
cd "$(dirname "$0")/.."

find_python() {  # $1 = major.minor; prints a working interpreter path or nothing
  local want=$1 cand root
  for cand in "python$want" "python3"; do
    if command -v "$cand" >/dev/null 2>&1 && "$cand" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$want'.split('.'))))" 2>/dev/null; then
      command -v "$cand"; return
    fi
  done
  if command -v pyenv >/dev/null 2>&1; then
    root=$(pyenv root)
    for cand in "$root"/versions/"$want".*/bin/python3; do
      [ -x "$cand" ] && { echo "$cand"; return; }
    done
  fi
  for cand in /usr/bin/python$want /usr/local/bin/python$want; do
    [ -x "$cand" ] && { echo "$cand"; return; }
  done
}

make_venv() {  # $1 = dir, $2 = python version, $3... = pip requirements
  local dir=$1 ver=$2; shift 2
  local want="$*"
  if [ -f "$dir/.stamp" ] && [ "$(cat "$dir/.stamp")" = "$want" ]; then return; fi
  local py; py=$(find_python "$ver")
  if [ -z "$py" ]; then
    echo "error: Python $ver is needed for $dir (bpy wheels exist only for it)." >&2
    echo "       Install it (e.g. 'pyenv install $ver') or put python$ver on PATH." >&2
    exit 1
  fi
  echo "setting up $dir with $py: $want"
  rm -rf "$dir"
  "$py" -m venv "$dir"
  "$dir/bin/python" -m pip install -q --disable-pip-version-check $want
  echo "$want" > "$dir/.stamp"
}

make_venv .venv 3.13 bpy==5.3.0 numpy pytest openimageio
if [ "${SKIP_BPY45:-0}" != 1 ]; then
  make_venv .venv-bpy45 3.11 bpy==4.5.15 numpy pytest
fi
