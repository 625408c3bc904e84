"""Find the flexfmu code an FMU's slave script runs on (inlined into every slave
script at build time, between the BOOTSTRAP markers: it must run before flexfmu
can be imported).  Returns a note for the log, or ""."""
import hashlib
import json
import os
import sys


def _bootstrap_flexfmu(here: str) -> str:
    """Inside an FMU (``resources/flexfmu`` beside this script): use an installed
    or already imported flexfmu when its files are identical to the FMU's copy
    (``flexfmu_manifest.json``: sha256 per file), else the FMU's own copy."""
    emb = os.path.join(here, "flexfmu")
    if not os.path.isdir(emb):
        return ""                                # running from the installed package
    try:
        with open(os.path.join(here, "flexfmu_manifest.json"), encoding="utf-8") as f:
            manifest = json.load(f)
    except (OSError, ValueError):
        manifest = None

    def same(pkg_dir: str) -> bool:
        if manifest is None:
            return False
        for rel, digest in manifest.items():
            try:
                with open(os.path.join(pkg_dir, rel), "rb") as f:
                    if hashlib.sha256(f.read()).hexdigest() != digest:
                        return False
            except OSError:
                return False
        return True

    def pkg_dir(mod) -> str:
        return os.path.dirname(os.path.abspath(mod.__file__))

    mod = sys.modules.get("flexfmu")
    if mod is not None:
        if os.path.abspath(pkg_dir(mod)) == os.path.abspath(emb) or same(pkg_dir(mod)):
            return ""
        # use it; the instances check the variable list
        return (f"flexfmu already imported from {pkg_dir(mod)} differs from this FMU's copy; "
                "using the imported one")
    saved = list(sys.path)
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    try:
        import flexfmu as mod  # lazy: the installed flexfmu, if any, looked up with the FMU's folder off sys.path
        if same(pkg_dir(mod)):
            return ""
        del sys.modules["flexfmu"]
    except ImportError:
        pass
    finally:
        sys.path[:] = saved
    if here not in sys.path:
        sys.path.insert(0, here)
    return ""
