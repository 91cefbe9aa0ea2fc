#!/usr/bin/env bash
# Tools for the glTF tests (tests/exporters, tests/clients): the Khronos glTF-Validator and three.js from npm,
# Blender as a Python module (PyPI bpy, in its own virtual environment since it pins its own numpy), Playwright for
# Python driving Debian's chromium (installed by .ci/run; Playwright never downloads a browser here).
set -euxo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive
# X and GL libraries bpy links against (most come with chromium already)
apt-get install -y -q --no-install-recommends libgl1 libx11-6 libxext6 libxfixes3 libxi6 libxrender1 libxt6 \
  libxkbcommon0 libxxf86vm1 libsm6 libice6 >/dev/null
npm ci --no-audit --no-fund
PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 python -m pip install -q 'playwright>=1.40' 'pillow>=10'
[ -x .venv-blender/bin/python ] || python -m venv .venv-blender
.venv-blender/bin/python -m pip install -q bpy==5.0.1
