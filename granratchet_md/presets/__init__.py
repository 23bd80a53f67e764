"""The embedded presets: specs shipped as package data (``granratchet_md/presets/*.toml``), each
opening with a comment block that describes it."""

from __future__ import annotations

from importlib import resources

from ..fields import SpecError, suggest


def preset_names() -> list[str]:
    """Names of the embedded presets (package data ``granratchet_md/presets/*.toml``)."""
    return sorted(p.name[:-5] for p in resources.files("granratchet_md.presets").iterdir()
                  if p.name.endswith(".toml"))


def preset_text(name: str) -> str:
    """TOML text of an embedded preset."""
    if name not in preset_names():
        raise SpecError("spec", f"no preset named {name!r}; presets: {', '.join(preset_names())}"
                        + suggest(name, preset_names()))
    return resources.files("granratchet_md.presets").joinpath(f"{name}.toml").read_text()


def preset_description(name: str) -> str:
    """The leading comment block of a preset, as one line of text."""
    lines = []
    for line in preset_text(name).splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    return " ".join(lines)
