#!/usr/bin/env bash
# Debian packages the simulation (headless MuJoCo rendering), speech test audio and the
# browser tests (Chromium through Playwright, Firefox ESR over WebDriver BiDi) need.
# Installs only what is missing; needs root (or sudo) the first time.
set -euo pipefail
pkgs=(libegl1 libgl1 libosmesa6 libgles2 espeak-ng libespeak-ng1 ffmpeg libsndfile1 libportaudio2 libusb-1.0-0
      chromium chromium-driver firefox-esr)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "installing Debian packages: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
