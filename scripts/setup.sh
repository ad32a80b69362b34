#!/usr/bin/env bash
# Idempotent set-up on a fresh Debian machine: system packages, a virtual environment in .venv,
# and the package built and installed with its C++ tests (build tree in build/py for ctest).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

APT_PACKAGES=(g++ libeigen3-dev libfcl-dev liburdfdom-dev libconsole-bridge-dev libnlopt-cxx-dev libyaml-cpp-dev libgtest-dev
              libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6)
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$PYTHON" -m venv .venv
fi
VPY=.venv/bin/python
# icub-models first: the C++ tests are configured with the path of its URDF.
$VPY -m pip install -q --disable-pip-version-check "icub-models>=2.0" numpy "cmake>=3.18" ninja
ICUB_URDF=$($VPY -c "import icub_models; print(icub_models.get_model_file('iCubGazeboV2_5'))")
echo "[setup] building and installing dshumanoid (C++ tests in build/py)"
$VPY -m pip install -q --disable-pip-version-check ".[test]" \
  -Cbuild-dir=build/py \
  -Ccmake.define.DSH_BUILD_TESTS=ON \
  -Ccmake.define.DSH_ICUB_URDF="$ICUB_URDF"
