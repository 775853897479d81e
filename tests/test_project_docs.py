"""The project describes itself: a short README whose links and commands exist, no work-history
wording in any file, experiment records named by date and topic."""

import os
import re
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(REPO, "README.md")
README_MAX_LINES = 350
HISTORY_WORDING = re.compile(r"\bsess" + r"ions?[ _-]?\d", re.IGNORECASE)
"""A work session by number ("... 12", "...s 24-41"); built in two parts so this file passes."""


def project_files() -> list[str]:
    """The repository's files (tracked, and untracked ones git does not ignore)."""
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                            cwd=REPO, capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    return [p for p in listed.stdout.splitlines() if os.path.isfile(os.path.join(REPO, p))]


def test_no_file_tells_the_projects_history_by_work_session():
    offenders = []
    for path in project_files():
        if HISTORY_WORDING.search(os.path.basename(path)):
            offenders.append(f"{path} (its name)")
            continue
        try:
            with open(os.path.join(REPO, path), encoding="utf-8") as f:
                text = f.read()
        except UnicodeDecodeError:
            continue  # binary: checkpoints, figures
        for number, line in enumerate(text.splitlines(), 1):
            if HISTORY_WORDING.search(line):
                offenders.append(f"{path}:{number}: {line.strip()[:80]}")
    assert not offenders, "\n".join(offenders[:20])


def test_experiment_records_are_named_by_date_and_topic():
    names = os.listdir(os.path.join(REPO, "docs", "experiments"))
    assert names
    assert [n for n in names if not re.fullmatch(r"\d{4}-\d{2}-\d{2}-[a-z0-9-]+\.md", n)] == []


def test_the_readme_is_a_short_guide_whose_links_and_recipes_exist():
    with open(README, encoding="utf-8") as f:
        text = f.read()
    assert len(text.splitlines()) <= README_MAX_LINES
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    paths = re.findall(r"`((?:docs|benchmarks|agents|loco_suite|tests)/[\w./-]+)`", text)
    missing = [p for p in links + paths if not p.startswith("http")
               and not os.path.exists(os.path.join(REPO, p.rstrip("/")))]
    assert not missing, missing
    from agents.recipes import recipes  # noqa: PLC0415 (torch-free data)

    named = set(re.findall(r"--recipe (\w+)", text))
    assert named and named <= set(recipes()), named - set(recipes())


def test_every_markdown_link_in_docs_resolves():
    missing = []
    for folder, _, files in os.walk(os.path.join(REPO, "docs")):
        for name in files:
            if not name.endswith(".md"):
                continue
            with open(os.path.join(folder, name), encoding="utf-8") as f:
                for link in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", f.read()):
                    if not link.startswith("http") and not os.path.exists(
                            os.path.normpath(os.path.join(folder, link))):
                        missing.append(f"{name}: {link}")
    assert not missing, missing
