"""rov_gym.cli_args: the one argument parser of every command line."""

from __future__ import annotations

import os

import pytest

from rov_gym.cli_args import (
    MAX_SEED,
    Parser,
    UsageError,
    bounded_float,
    bounded_int,
    integer,
    names,
    nonempty,
    output_path,
    parse_seed,
    parse_seeds,
)


def test_one_seed_range_for_every_command():
    assert MAX_SEED == 2**32 - 1  # what numpy's legacy seeding (SB3, Ray Tune) accepts
    assert parse_seeds(f"0,{MAX_SEED}") == [0, MAX_SEED]
    assert parse_seed(str(MAX_SEED)) == MAX_SEED
    for text in (str(MAX_SEED + 1), "-1"):
        with pytest.raises(UsageError):
            parse_seed(text)
    with pytest.raises(UsageError, match=r"seeds must lie in \[0, 4294967295\]"):
        parse_seeds(f"0-{MAX_SEED + 1}".replace("0-", f"{MAX_SEED}-"))


@pytest.mark.parametrize("text", ["", " ", "1e3", "2.5", "true", "0x10", "1_000", "9" * 50])
def test_bounded_int_takes_plain_integers_only(text):
    with pytest.raises(UsageError, match=r"--n must be an integer in \[1, 10\], got "):
        bounded_int(text, "--n", 1, 10)


def test_bounded_float_refuses_non_finite_and_out_of_range():
    assert bounded_float("0.5", "--x", 0.0, 1.0) == 0.5
    for text in ("nan", "inf", "-inf", "1.5", "", "x"):
        with pytest.raises(UsageError, match=r"--x must be a number in \[0, 1\]"):
            bounded_float(text, "--x", 0.0, 1.0)
    with pytest.raises(UsageError, match=r"\(0, 1\)"):
        bounded_float("0", "--x", 0.0, 1.0, low_inclusive=False, high_inclusive=False)


@pytest.mark.parametrize("values", ["", ",", "default,,", ["pd", ""], [" "], []])
def test_an_empty_name_is_refused_never_read_as_the_default(values):
    with pytest.raises(UsageError):
        names(values, "--scenarios")
    assert names(None, "--scenarios") is None
    assert names(["pd,mpc", "pid"], "--agents") == ["pd", "mpc", "pid"]


def test_empty_values_and_bad_output_names_are_refused():
    with pytest.raises(UsageError, match="--env must not be empty"):
        nonempty("  ", "--env")
    with pytest.raises(UsageError, match="--out must not be empty"):
        output_path("", "--out")
    with pytest.raises(UsageError, match="not valid UTF-8"):
        output_path(os.fsdecode(b"results\xff"), "--out")
    assert output_path("runs/a", "--out") == "runs/a"


def test_the_parser_says_what_was_wrong_in_one_line(capsys):
    p = Parser(prog="rov-x")
    p.add_argument("--episodes", type=integer(1, 10))
    p.add_argument("--algo", choices=["ppo", "sac"])
    for argv, needle in (
        (["--episodes", "0"], "rov-x: error: --episodes must be an integer in [1, 10], got 0"),
        (["--episodes", "x"], "--episodes must be an integer in [1, 10], got 'x'"),
        (["--algo", "a2c"], "--algo invalid choice: 'a2c'"),
        (["--nope"], "unrecognized arguments: --nope"),
    ):
        with pytest.raises(SystemExit) as exc:
            p.parse_args(argv)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and needle in err and err.count("\n") == 1, err


def test_an_undecodable_name_in_a_message_is_printed_escaped(capsys):
    # found by tests/test_fuzz.py: rov-train --resume 'bad\udcff' died printing its error
    from rov_gym.cli_args import exit_usage

    name = os.fsdecode(b"bad\xff")
    assert exit_usage("rov-x", f"--resume {name}: no checkpoint\nthere") == 2
    assert capsys.readouterr().err == "rov-x: error: --resume bad\\udcff: no checkpoint there\n"
