"""The figures of docs/results.md that come from the shipped cards are the cards' figures."""

import importlib.util
import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
SCRIPT = ROOT / "docs" / "scripts" / "card_tables.py"


@pytest.fixture(scope="module")
def card_tables():
    spec = importlib.util.spec_from_file_location("card_tables", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_results_page_shows_the_cards_tables(card_tables):
    made = card_tables.tables()
    on_page = card_tables.page_tables((ROOT / "docs" / "results.md").read_text())
    assert set(made) <= set(on_page), "a card table is missing from docs/results.md"
    for name, table in made.items():
        assert on_page[name] == table, f"docs/results.md's {name} is not the cards': python {SCRIPT.relative_to(ROOT)}"


def test_a_card_that_changes_changes_its_table(card_tables, tmp_path):
    for card in (ROOT / "weights").glob("*.json"):
        shutil.copy(card, tmp_path / card.name)
    before = card_tables.tables(tmp_path)
    card = json.loads((tmp_path / "bowl.json").read_text())
    card["evaluation"]["scarp+icp"]["cd_x1e3"] *= 1.01
    (tmp_path / "bowl.json").write_text(json.dumps(card))
    after = card_tables.tables(tmp_path)
    assert after["table-1"] != before["table-1"] and after["robustness"] == before["robustness"]
