"""The API reference, generated from the docstrings with pdoc: `python scripts/build_api_docs.py [DIR]`
writes HTML into DIR (default docs/api, not committed: build it locally); open DIR/index.html."""
from __future__ import annotations

import sys
from pathlib import Path

#: The public modules; each name in their __all__ gets a section.
PUBLIC_MODULES = ["dshumanoid", "dshumanoid.campaign", "dshumanoid.collision", "dshumanoid.control",
                  "dshumanoid.conventions", "dshumanoid.ds", "dshumanoid.ik", "dshumanoid.learn", "dshumanoid.learn.example",
                  "dshumanoid.models", "dshumanoid.sim", "dshumanoid.sim.viewer", "dshumanoid.walking"]


def build(out: Path) -> list[Path]:
    """Write the reference into `out`; returns the HTML files written."""
    import warnings

    import pdoc
    import pdoc.render

    pdoc.render.configure(docformat="markdown", show_source=False, footer_text="dshumanoid API reference")
    with warnings.catch_warnings():  # "dshumanoid" already brings its submodules: the list only orders them
        warnings.filterwarnings("ignore", message="The module specification", category=UserWarning)
        pdoc.pdoc(*PUBLIC_MODULES, "!dshumanoid.bench", "!dshumanoid.scenarios", output_directory=out)
    return sorted(out.rglob("*.html"))


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "docs" / "api"
    files = build(target)
    print(f"API reference: {len(files)} pages in {target} (open {target / 'index.html'})")
