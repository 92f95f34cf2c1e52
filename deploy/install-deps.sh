#!/usr/bin/env bash
# Installs, with apt, every Debian package hair-rig needs to build, test and run
# (DESIGN §3), then the browser tests' one npm package (playwright-core, pinned by
# tests/browser/package-lock.json) with `npm ci`. Idempotent: running it again installs nothing
# new. Run as root.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git
  # sensors and devices
  libopenni2-dev libopenni2-0 openni2-utils libusb-1.0-0-dev libv4l-dev libgphoto2-dev
  # messaging
  libzmq3-dev cppzmq-dev libsodium-dev libprotobuf-dev protobuf-compiler
  # vision, point clouds, optimisation
  libopencv-dev opencv-data libpcl-dev libnanoflann-dev libceres-dev libjpeg62-turbo-dev libeigen3-dev libzstd-dev libssl-dev
  # command line, logging, config, JSON
  libcli11-dev libspdlog-dev libfmt-dev libyaml-cpp-dev nlohmann-json3-dev
  # hair-server's web console (server/web) and its browser tests (tests/browser)
  libcpp-httplib-dev chromium nodejs
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # the fuzz targets (tests/fuzz): clang with libFuzzer, ASan and UBSan
  clang-14 libclang-rt-14-dev libfuzzer-14-dev
  # real stereo photos for calib_realdata_test: OpenCV's left/right chessboard pairs (~96 MB)
  opencv-doc
  # the ICP benchmark's peer (tests/bench/icp); the build leaves it out where it is missing
  libopen3d-dev
  # rendering and the LAN test hosts
  blender iproute2
  # deploy/soak.sh: its JSON and sums
  python3
  # scale-out of batch reconstruction (deploy/slurm, deploy/parallel, tests/integration/scaleout_test)
  slurmctld slurmd slurm-client munge parallel
)

if [[ $(id -u) -ne 0 ]]; then
  echo "install-deps.sh: run as root (it calls apt-get install)" >&2
  exit 1
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

# Debian's nodejs comes without npm; a NodeSource nodejs has it built in.
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps.sh: all ${#packages[@]} packages already installed"
else
  echo "install-deps.sh: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# playwright-core for the browser tests, exactly as the lock file has it (no browser download:
# the tests drive /usr/bin/chromium). Owned by whoever owns the checkout.
browser_tests="$(cd "$(dirname "$0")/.." && pwd)/tests/browser"
locked=$(node -p "require('$browser_tests/package-lock.json').packages['node_modules/playwright-core'].version")
installed=$(node -p "require('$browser_tests/node_modules/playwright-core/package.json').version" 2>/dev/null || true)
if [[ "$installed" == "$locked" ]]; then
  echo "install-deps.sh: playwright-core $locked already installed in $browser_tests"
else
  owner=$(stat -c %U "$browser_tests")
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 runuser -u "$owner" -- npm ci --prefix "$browser_tests" --no-audit --no-fund
fi
