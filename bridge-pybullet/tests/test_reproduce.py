"""scripts/reproduce.py reads every documented value from the docs: each table and sentence it
looks for must be there, or a rerun would count the figure as not as documented."""

import importlib.util
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("reproduce", REPO / "scripts" / "reproduce.py")
reproduce = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reproduce)

DOC = (REPO / "docs" / "results.md").read_text()

# (section, the first header cells of its table, rows at least)
TABLES = [
    ("Episodes", "object", 15),
    ("The ablation", "controller", 8),
    ("Reproducing the paper", "u | engine", 6),
    ("Reproducing the paper", "u | force branch from", 12),
    ("Reproducing the paper", "cell | Exp1", 2),
    ("Gravity and generalisation", "gravity | all 200", 5),
    ("Gravity and generalisation", "gravity | 10–50 g", 5),
    ("Gravity and generalisation", "gravity | friction ≥ 0.4 (176) | all 200", 5),
    ("Three engines", "object", 9),
    ("Three engines", "host", 4),
    ("MuJoCo in Rust", "", 7),
    ("The episode benchmark", "placement", 2),
    ("Latency", "", 7),
]


@pytest.mark.parametrize("title,header,rows", TABLES)
def test_every_table_it_reads_is_there(title, header, rows):
    assert len(reproduce.table_rows(reproduce.section(DOC, title), header)) >= rows


def test_the_run_pages_it_compares_with_are_there():
    for page, header in (("sensitivity/sensitivity.md", "key"), ("factorial/factorial.md", "u")):
        assert len(reproduce.table_rows((REPO / "docs" / page).read_text(), header)) >= 70


def test_failure_words_read_back():
    rates = {"failures": {"grasp": 1, "finger_collision": 2, "surface_change": 1, "object_lost": 3, "timeout": 0,
                          "component_died": 0}, "inaccurate": 4}
    words = reproduce.failure_words(rates)
    assert words == "3 lost, 1 grasp, 2 collisions, 1 surface change, 4 above the bound"
    assert reproduce.failure_counts(words) == {"object_lost": 3, "grasp": 1, "finger_collision": 2,
                                                "surface_change": 1, "inaccurate": 4}
    assert reproduce.failure_counts("none") == {}


def test_times_are_compared_as_ratios_and_ranges():
    assert reproduce.within_ratio(3.3, 2.9) and not reproduce.within_ratio(3.3, 1.9)
    assert reproduce.within_range("13 829–14 537", 9300) and not reproduce.within_range("10–12", 19)
