"""The tables, links, lists and scripts of a report page, read with the standard library's HTML parser (the
tests of the summary pages compare them with the JSON and CSV files beside the page)."""
from __future__ import annotations

import json
import shutil
import subprocess
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path


@dataclass
class Cell:
    text: str
    attrs: dict[str, str]


@dataclass
class Table:
    classes: str
    rows: list[list[Cell]] = field(default_factory=list)
    row_classes: list[str] = field(default_factory=list)

    def body(self) -> list[list[Cell]]:
        """The rows below the head (a row of <th> cells only is a head)."""
        return [r for r, head in zip(self.rows, self._heads) if not head]

    def head(self) -> list[str]:
        return [c.text for r, head in zip(self.rows, self._heads) if head for c in r][:]

    _heads: list[bool] = field(default_factory=list)


class PageTables(HTMLParser):
    def __init__(self, text: str):
        super().__init__()
        self.tables: list[Table] = []
        self.links: list[tuple[str, str, str]] = []
        self.items: dict[str, list[str]] = {}   # <ul class> -> its items' text
        self.scripts: dict[str, str] = {}
        self._table: list[Table] = []
        self._cell: Cell | None = None
        self._ul: list[str] = []
        self._li: list[str] | None = None
        self._script: str | None = None
        self._row_head = True
        self.feed(text)

    def table(self, cls: str) -> Table:
        (found,) = [t for t in self.tables if cls in t.classes.split()]
        return found

    def handle_starttag(self, tag, attrs):
        a = {k: v or "" for k, v in attrs}
        for key in ("src", "href"):
            if key in a:
                self.links.append((tag, key, a[key]))
        if tag == "table":
            self._table.append(Table(a.get("class", "")))
            self.tables.append(self._table[-1])
        elif tag == "tr" and self._table:
            self._table[-1].rows.append([])
            self._table[-1].row_classes.append(a.get("class", ""))
            self._table[-1]._heads.append(True)
        elif tag in ("td", "th") and self._table:
            self._cell = Cell("", a)
            if tag == "td":
                self._table[-1]._heads[-1] = False
        elif tag == "ul":
            self._ul.append(a.get("class", ""))
            self.items.setdefault(self._ul[-1], [])
        elif tag == "li":
            self._li = []
        elif tag == "script":
            self._script = a.get("id", "code")
            self.scripts[self._script] = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._table[-1].rows[-1].append(self._cell)
            self._cell = None
        elif tag == "table" and self._table:
            self._table.pop()
        elif tag == "li" and self._li is not None:
            self.items[self._ul[-1] if self._ul else ""].append("".join(self._li))
            self._li = None
        elif tag == "ul" and self._ul:
            self._ul.pop()
        elif tag == "script":
            self._script = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.text += data
        if self._li is not None:
            self._li.append(data)
        if self._script is not None:
            self.scripts[self._script] += data

    def charts(self) -> list[dict]:
        return json.loads(self.scripts["chart-data"])


def read_page(path: Path) -> PageTables:
    return PageTables(path.read_text(encoding="utf-8"))


def self_contained(text: str, page: PageTables) -> bool:
    """Nothing fetched: no src at all, every href relative (a sample's folder), no URL but the SVG namespace."""
    return not any(key == "src" for _t, key, _v in page.links) and \
        all(":" not in href for _t, key, href in page.links if key == "href") and \
        text.count("http") == text.count("http://www.w3.org/2000/svg")


def draw_under_node(page: PageTables) -> dict | None:
    """What the page's chart script draws under node with tests/output/dom_shim.js (None without node)."""
    if shutil.which("node") is None:
        return None
    shim = Path(__file__).parent / "output" / "dom_shim.js"
    payload = json.dumps({"data": page.charts(), "script": page.scripts["code"]})
    proc = subprocess.run(["node", str(shim)], input=payload, capture_output=True, text=True, timeout=60)
    return json.loads(proc.stdout)
