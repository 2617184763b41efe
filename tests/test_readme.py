"""The README's promises: its plugin example runs, and every pipeline it lists exists."""

import json
import re

from conftest import ROOT, run_cli

README = (ROOT / "README.md").read_text()


def code_block(after: str, lang: str) -> str:
    start = README.index(after)
    match = re.compile(rf"```{lang}\n(.*?)```", re.S).search(README, start)
    assert match, f"no ```{lang} block after {after!r}"
    return match.group(1)


def test_plugin_example_runs_as_documented(tmp_path):
    source = code_block("## Writing a node", "python")
    (tmp_path / "myplugin.py").write_text(source)
    command = code_block("Use it from a folder", "sh").strip()
    assert command.startswith("streamreen launch ")
    line = re.search(r'"(.*)"', command).group(1)
    r = run_cli("launch", line, "--plugin-path", str(tmp_path), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    records = [json.loads(x) for x in (tmp_path / "m.jsonl").read_text().splitlines()]
    assert len(records) == 30 and all(rec["levels"] == 3 for rec in records)


def test_every_pipeline_file_is_listed():
    for path in sorted((ROOT / "pipelines").glob("*.yaml")):
        assert f"`{path.name}`" in README, f"{path.name} is not described in the README"


def test_every_builtin_node_is_listed():
    from streamreen import default_registry

    for name in default_registry().names():
        assert f"| `{name}` |" in README, f"node {name} is not in the README"


def heading_anchors(text: str) -> set[str]:
    """GitHub's anchors for a Markdown text's headings (fenced code left out)."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in re.findall(r"^#+ (.+)$", text, re.M)}


def test_links_in_the_readme_and_docs_resolve():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    broken = []
    for page in pages:
        text = page.read_text()
        for target in re.findall(r"\]\(([^)\s]+)\)", text) + re.findall(r'<img src="([^"]+)"', text):
            if target.startswith(("http://", "https://", "mailto:")):
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.name}: {target} (no such file)")
            elif anchor and file.suffix == ".md" and anchor not in heading_anchors(file.read_text()):
                broken.append(f"{page.name}: {target} (no such heading)")
    assert broken == []
