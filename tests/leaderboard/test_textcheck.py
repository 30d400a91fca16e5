"""The mechanism that checks numbers in prose (tests/leaderboard/textcheck.py)."""

from __future__ import annotations

import pytest

from tests.leaderboard.textcheck import NUM, Check, Exempt, check_failures, parse_number, printed_matches, uncovered


@pytest.mark.parametrize(("text", "value", "half"), [
    ("159 198", 159198.0, 0.5), ("1,196,143", 1196143.0, 0.5), ("0.83", 0.83, 0.005), ("-0.467", -0.467, 0.0005),
    ("+3 235", 3235.0, 0.5), ("6.2e-6", 6.2e-6, 5e-8), ("48", 48.0, 0.5),
])
def test_parse_number_gives_the_value_and_the_printed_precision(text: str, value: float, half: float) -> None:
    got, got_half = parse_number(text)
    assert got == pytest.approx(value) and got_half == pytest.approx(half)


def test_parse_number_refuses_text() -> None:
    with pytest.raises(ValueError, match="printed number"):
        parse_number("twelve")


def test_printed_precision_decides() -> None:
    assert printed_matches("159 198", 159197.69) and not printed_matches("159 198", 159196.9)
    assert printed_matches("6.2e-6", 6.24e-6) and not printed_matches("6.2e-6", 6.26e-6)
    assert not printed_matches("1", float("nan"))


TEXT = "IPSO's median is 170 869 and LMPSO's median is 175 018 (seed `lmpso[elite=0.05]`).\n"


def test_a_check_reads_the_number_in_its_sentence() -> None:
    ipso = Check("x.md", rf"IPSO's median is {NUM}", lambda: 170869.2, "IPSO")
    assert check_failures(ipso, TEXT) == []
    swapped = TEXT.replace("170 869", "@").replace("175 018", "170 869").replace("@", "175 018")
    assert check_failures(ipso, swapped) == ["x.md: IPSO: printed 175 018, the data give 170,869"]


def test_a_pattern_must_match_once() -> None:
    loose = Check("x.md", rf"median is {NUM}", lambda: 170869.0, "any median")
    assert "matches 2 times" in check_failures(loose, TEXT)[0]
    wrong_count = Check("x.md", rf"IPSO's median is {NUM}", lambda: [1.0, 2.0], "IPSO")
    assert "1 numbers captured, 2 expected" in check_failures(wrong_count, TEXT)[0]


def test_uncovered_lists_what_no_check_or_exemption_claims() -> None:
    ipso = Check("x.md", rf"IPSO's median is {NUM}", lambda: 170869.0, "IPSO")
    left = uncovered("x.md", TEXT, [ipso], [])
    assert [item.split(": ")[1].split(" in ")[0] for item in left] == ["175 018"]  # the code span's digits are code
    assert uncovered("x.md", TEXT, [ipso], [Exempt("x.md", r"LMPSO's median is [\d ]+", "a reason")]) == []
