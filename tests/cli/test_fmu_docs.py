"""docs/fmus/<Name>.md are generated from each model.toml (vsj_cosim/fmubuild/doc_md.py): regenerated here and
compared with the committed pages, so a model.toml change without `python build_fmu.py --docs` fails CI."""
from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import ROOT
from vsj_cosim.fmubuild import builder, doc_md, model_folders

DOCS = ROOT / "docs" / "fmus"


@pytest.mark.parametrize("folder", model_folders(), ids=lambda f: f.name)
def test_committed_fmu_page_matches_its_model_toml(folder):
    model = builder.load_model(folder)
    page = DOCS / f"{model.name}.md"
    assert page.is_file(), f"{page} is missing: run python build_fmu.py --docs"
    assert page.read_text(encoding="utf-8") == doc_md.generate_markdown(model), \
        f"{page} is out of date with {folder / 'model.toml'}: run python build_fmu.py --docs"
    text = page.read_text(encoding="utf-8")
    for v in model.variables:  # every variable, with its description
        assert f"| `{v.name}` | {v.causality} " in text, v.name
    for v in model.variables:
        if v.causality == "parameter" and not v.enum:
            assert f"[{doc_md._num(v.min, v.type)}, {doc_md._num(v.max, v.type)}]" in text, v.name


def test_build_fmu_docs_writes_the_pages(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--docs", str(tmp_path)], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{f.name}.md" for f in model_folders())
    for page in tmp_path.iterdir():
        assert page.read_text() == (DOCS / page.name).read_text()
