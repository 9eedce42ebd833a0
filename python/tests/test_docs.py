"""Every example in the docs runs: the `>>>` examples of docs/python.md, block by block in
one namespace, and the docstrings of the package."""

import doctest
import pathlib
import re
import warnings

import senloc

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_docs_python_md_examples():
    text = (ROOT / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    globs = {}
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    parser = doctest.DocTestParser()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, b in enumerate(blocks):
            test = parser.get_doctest(b, globs, f"docs/python.md block {i + 1}", "docs/python.md", 0)
            runner.run(test, clear_globs=False)
            globs = test.globs
    assert runner.failures == 0, f"{runner.failures} docs example(s) failed"


def test_package_docstrings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = doctest.testmod(senloc, optionflags=doctest.ELLIPSIS)
    assert r.attempted > 0 and r.failed == 0
