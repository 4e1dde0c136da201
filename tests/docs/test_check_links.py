"""check_links.py itself: it must catch what a fresh clone would show broken.

Each test builds a tiny git repository (files added, nothing committed) and runs the checker on it.
"""
import os
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import check_links  # noqa: E402


def repo(tmp_path, files, ignored=()):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / ".gitignore").write_text("".join(p + "\n" for p in ignored))
    for path, text in files.items():
        f = tmp_path / path
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text, encoding="utf-8")
    subprocess.run(["git", "-C", str(tmp_path), "add", "-A"], check=True)
    return tmp_path


def problems(root):
    tracked, folders = check_links.tracked_files(str(root), "git")
    return check_links.check(str(root), check_links.default_files(str(root)), tracked, folders)


def test_clean_docs_pass(tmp_path):
    root = repo(tmp_path, {
        "README.md": "# dsh\n\n## The two commands\n\nSee [design](docs/design.md#adding-a-method), "
                     "[below](#the-two-commands), [the tree](include/), ![plot](docs/a.png) and "
                     "[a site](https://example.org/x.png).\n\n[ref]: docs/design.md\n",
        "docs/design.md": "# Design\n\n### Adding a method\n\n[back](../README.md#dsh) "
                          "[`dsh::strategy` and `plan.hpp`](#dshstrategy-and-planhpp)\n\n"
                          "## `dsh::strategy` and `plan.hpp`\n",
        "docs/a.png": "png",
        "include/dsh/x.hpp": "",
        "examples/04-volume-render/README.md": "[oracle](../../docs/design.md) `[not a link](nowhere.md)`\n"
                                               "```\n[in code](nowhere.md) this machine\n```\n",
    })
    assert problems(root) == []


def test_link_into_an_ignored_folder_fails_even_though_the_file_exists(tmp_path):
    root = repo(tmp_path, {"README.md": "![fig](results/fig7.png)\n[r](results/README.md)\n",
                           "results/fig7.png": "png", "results/README.md": "x"}, ignored=["results/"])
    found = problems(root)
    assert len(found) == 2 and all("not tracked by git" in p for p in found)


def test_missing_file_image_and_reference_fail(tmp_path):
    root = repo(tmp_path, {"README.md": "[a](docs/missing.md) ![b](b.png) <img src=\"c.png\">\n\n[d]: e.md\n"})
    found = problems(root)
    assert len(found) == 4 and all("does not exist" in p for p in found)


def test_bad_anchor_fails(tmp_path):
    root = repo(tmp_path, {"README.md": "# Title\n[x](#nope) [y](docs/d.md#gone) [z](docs/d.md#here)\n",
                           "docs/d.md": "## Here\n"})
    found = problems(root)
    assert len(found) == 2 and "'#nope'" in found[0] and "'gone'" in found[1]


def test_outside_the_repository_fails(tmp_path):
    root = repo(tmp_path, {"README.md": "[data](../shared/data/ct.npz)\n"})
    assert "outside the repository" in problems(root)[0]


@pytest.mark.parametrize("phrase", ["this machine", "this 2-core machine", "on our box", "This VM"])
def test_machine_specific_wording_fails(tmp_path, phrase):
    root = repo(tmp_path, {"README.md": "Measured on %s, once.\n" % phrase})
    found = problems(root)
    assert len(found) == 1 and "machine-specific wording" in found[0]


def test_not_a_git_checkout_skips(tmp_path):
    (tmp_path / "README.md").write_text("x\n")
    with pytest.raises(SystemExit) as e:
        check_links.tracked_files(str(tmp_path), "git")
    assert e.value.code == check_links.SKIP
