#!/usr/bin/env bash
# Idempotent set-up on a fresh Debian machine: system packages, a virtual environment in .venv,
# and the package built and installed with its C++ tests (build tree in build/py for ctest).
# Runs as root or through sudo; says which step failed (and what it needs) when one does.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

fail() { echo "[setup] FAILED: $*" >&2; exit 1; }

APT_PACKAGES=(g++ libeigen3-dev libfcl-dev liburdfdom-dev libconsole-bridge-dev libnlopt-cxx-dev libyaml-cpp-dev libgtest-dev
              libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 ca-certificates)
PYTHON="${PYTHON:-python3}"
# A bare Debian has no python3, or one without venv/ensurepip and without the headers pybind11 needs.
if ! command -v "$PYTHON" >/dev/null 2>&1; then
  APT_PACKAGES+=(python3 python3-venv python3-dev)
else
  "$PYTHON" -c "import venv, ensurepip" >/dev/null 2>&1 || APT_PACKAGES+=(python3-venv)
  "$PYTHON" -c "import os, sysconfig; assert os.path.isfile(os.path.join(sysconfig.get_paths()['include'], 'Python.h'))" \
    >/dev/null 2>&1 || APT_PACKAGES+=(python3-dev)
fi

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || fail "Debian packages missing (${missing[*]}): run as root, or install sudo"
    SUDO="sudo"
  fi
  $SUDO apt-get update -qq || fail "apt-get update: the Debian package mirror is unreachable (network, proxy or " \
                                   "sources.list?); needed: ${missing[*]}"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null ||
    fail "apt-get install ${missing[*]}"
fi

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$PYTHON" -m venv .venv || fail "$PYTHON -m venv .venv (on Debian the venv module is the package python3-venv)"
fi
VPY=.venv/bin/python
pip_install() {
  $VPY -m pip install -q --disable-pip-version-check "$@" ||
    fail "pip install $* (is PyPI reachable? pip's message is above)"
}
# icub-models first: the C++ tests are configured with the path of its URDF.
pip_install "icub-models>=2.0" numpy "cmake>=3.18" ninja
ICUB_URDF=$($VPY -c "import icub_models; print(icub_models.get_model_file('iCubGazeboV2_5'))")
echo "[setup] building and installing dshumanoid (C++ tests in build/py)"
pip_install ".[test]" \
  -Cbuild-dir=build/py \
  -Ccmake.define.DSH_BUILD_TESTS=ON \
  -Ccmake.define.DSH_ICUB_URDF="$ICUB_URDF"
