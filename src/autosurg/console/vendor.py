"""Vendor three.js into the console's static folder at set-up time (``make setup``).

The page's 3D view uses three.js (the ``three`` package of the npm registry, pinned to
:data:`THREE_VERSION`). At set-up time ``npm pack`` fetches that one package and its module
build and orbit controls are copied to ``static/vendor/``; at run time the console serves
them from there: no CDN, no network. Run ``python -m autosurg.console.vendor``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

THREE_VERSION = "0.187.0"
VENDOR = Path(__file__).parent / "static" / "vendor"
#: member of the npm tarball -> path under :data:`VENDOR`
FILES = {
    "package/build/three.module.js": "three.module.js",
    "package/build/three.core.js": "three.core.js",
    "package/examples/jsm/controls/OrbitControls.js": "addons/controls/OrbitControls.js",
    "package/LICENSE": "LICENSE-three.txt",
}


def vendored() -> bool:
    """Whether three.js is in place."""
    return all((VENDOR / p).is_file() for p in FILES.values())


def vendor(force: bool = False) -> Path:
    """Fetch three.js with npm (once) and copy the files the page needs; returns the folder."""
    if vendored() and not force:
        return VENDOR
    npm = shutil.which("npm")
    if npm is None:
        raise SystemExit("npm is missing: install Debian's npm package to vendor three.js for the console's 3D view.")
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [npm, "pack", f"three@{THREE_VERSION}", "--silent"],
            cwd=tmp,
            check=True,
            stdout=subprocess.DEVNULL,
            timeout=600,
        )
        with tarfile.open(Path(tmp) / f"three-{THREE_VERSION}.tgz") as tar:
            for member, dest in FILES.items():
                out = VENDOR / dest
                out.parent.mkdir(parents=True, exist_ok=True)
                src = tar.extractfile(member)
                if src is None:
                    raise SystemExit(f"three {THREE_VERSION} has no {member}.")
                out.write_bytes(src.read())
    (VENDOR / "VERSION").write_text(THREE_VERSION + "\n")
    return VENDOR


if __name__ == "__main__":
    print(f"three.js {THREE_VERSION} in {vendor(force='--force' in sys.argv)}")
