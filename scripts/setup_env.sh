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

make_venv .venv 3.13 bpy==5.3.0 numpy==2.5.5 numba==0.68.1 pytest==9.2.0 pytest-xdist==3.8.0 openimageio==3.2.2.0 jinja2==3.1.6 markupsafe==3.0.4
if [ "${SKIP_BPY45:-0}" != 1 ]; then
  make_venv .venv-bpy45 3.11 bpy==4.5.15 numpy==1.26.4 numba==0.68.1 pytest==9.2.0 pytest-xdist==3.8.0 jinja2==3.1.6 markupsafe==3.0.4
fi

# --- Slurm and munge for the farm (renders/farm/, tests/test_farm_slurm.py) ----------
# Debian's slurm-wlm and munge, from the system package manager (versions not pinned:
# the distribution's). Only as root and only when missing; otherwise say why and go on:
# the farm then renders with its local pool and the Slurm test reports itself skipped.
install_slurm() {
  local missing=0 cmd
  for cmd in sbatch slurmctld slurmd munged mungekey; do
    PATH="$PATH:/usr/sbin:/sbin" command -v "$cmd" >/dev/null 2>&1 || missing=1
  done
  [ "$missing" = 0 ] && return
  if [ "${SKIP_SLURM:-0}" = 1 ]; then
    echo "note: SKIP_SLURM=1: not installing slurm-wlm and munge"; return
  fi
  if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "note: slurm-wlm and munge are not installed and cannot be installed here" \
         "(needs root and apt-get): make farm uses its local pool, the Slurm test is skipped"
    return
  fi
  echo "installing slurm-wlm and munge with apt-get (for the farm and its Slurm test)"
  if ! { DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null 2>&1 ||
         { apt-get update -q >/dev/null &&
           DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null; }; }; then
    echo "note: apt-get could not install slurm-wlm and munge: make farm uses its local" \
         "pool, the Slurm test is skipped"
  fi
}
install_slurm

# --- Mesa's software OpenGL for EEVEE (tests/test_fallback_without_osl.py, make test-eevee) --
# The pip bpy opens EGL; without a GPU, Mesa's llvmpipe renders EEVEE. Debian's packages,
# installed only as root and only when missing; otherwise the EEVEE test fails saying why.
install_mesa() {
  dpkg -s libegl-mesa0 libgl1-mesa-dri libegl1 >/dev/null 2>&1 && return
  command -v dpkg >/dev/null 2>&1 || return
  if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "note: Mesa's EGL (libegl-mesa0, libgl1-mesa-dri) is missing and cannot be" \
         "installed here (needs root and apt-get): make test-eevee will fail saying so"
    return
  fi
  echo "installing libegl-mesa0 and libgl1-mesa-dri with apt-get (EEVEE without a GPU)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null 2>&1 ||
    { apt-get update -q >/dev/null &&
      DEBIAN_FRONTEND=noninteractive apt-get install -y -q libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null; } ||
    echo "note: apt-get could not install Mesa's EGL: make test-eevee will fail saying so"
}
install_mesa

# --- Valgrind for make bench-count (renders/bench/count.py, tests/test_bench_count.py) ---
# Its callgrind counts instructions and simulated branch mispredictions inside OSL.
# Debian's package, installed only as root and only when missing; otherwise the test
# fails saying why.
install_valgrind() {
  command -v valgrind >/dev/null 2>&1 && command -v callgrind_control >/dev/null 2>&1 && return
  if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "note: valgrind is missing and cannot be installed here (needs root and" \
         "apt-get): make bench-count and tests/test_bench_count.py will fail saying so"
    return
  fi
  echo "installing valgrind with apt-get (make bench-count)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q valgrind >/dev/null 2>&1 ||
    { apt-get update -q >/dev/null &&
      DEBIAN_FRONTEND=noninteractive apt-get install -y -q valgrind >/dev/null; } ||
    echo "note: apt-get could not install valgrind: make bench-count will fail saying so"
}
install_valgrind
