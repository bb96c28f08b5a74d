"""Generated documentation is current: docs/scenarios.md is what tools/gen_docs.py writes from
the key declarations (cosim/core/schema.py) and the unit and plant registries."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_scenarios_doc_is_generated_from_the_declarations():
    check = subprocess.run([sys.executable, "tools/gen_docs.py", "--check"], cwd=ROOT,
                           capture_output=True, text=True)
    assert check.returncode == 0, check.stderr


def test_scenarios_doc_holds_every_declared_key_and_registered_type():
    """Independently of the generator: every key name and unit type appears in the page."""
    from cosim.core import schema
    from cosim.core.registry import unit_types
    text = (ROOT / "docs" / "scenarios.md").read_text()
    for param in schema.RUN_KEYS + schema.UNIT_KEYS + schema.CONNECTION_KEYS:
        assert f"| `{param.name}` |" in text, param.name
    own = [n for n, t in unit_types().items() if t.module.split(".")[0] in ("cosim",
                                                                              "controllers")]
    for name in own:
        assert f"#### `{name}` (" in text, name
    assert "| `step` | a real number > 0 [s] | `0.002` |" in text


def test_readme_frames_exist_and_show_the_command_that_made_them():
    """Every image of the README is a PNG in docs/, and the animate command that writes it is
    shown in the code block after it."""
    import re
    text = (ROOT / "README.md").read_text()
    images = re.findall(r"!\[[^\]]*\]\((docs/[^)]+\.png)\)", text)
    assert {"docs/images/flexible_link.png", "docs/images/continuum_robot.png"} <= set(images)
    for image in images:
        assert (ROOT / image).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", image
        after = text[text.index(f"]({image})"):]
        block = after[after.index("```"):][:after[after.index("```") + 3:].index("```") + 3]
        assert re.search(rf"flexcosim animate \S+\.mcap .*-o {re.escape(image)}", block), image
