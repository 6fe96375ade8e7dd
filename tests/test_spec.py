"""Checker: horizons by hand, the fragment, names, declarations, warnings, bundled specs."""

from pathlib import Path

import pytest

import stlc
from stlc.errors import FragmentError, SpecError, StlcError
from stlc.syntax.horizon import hrz
from stlc.syntax.parser import parse

SPECS = sorted(Path(__file__).resolve().parents[1].joinpath("specs").glob("*.stl"))

# hrz counts samples: atom 1; F/G[a,b) phi: b - 1 + hrz(phi); phi U[a,b) psi: b - 1 + max
HRZ = [
    ("a", 1),
    ("x > 1 & y < 2", 1),
    ("!a", 1),
    ("F[0,3) a", 3),
    ("G[0,2) a", 2),
    ("F[2,5) a", 5),
    ("G[0,2] a", 3),
    ("F[0,12) G[0,2) Goal", 13),
    ("F[0,3) A & F[0,3) B", 3),
    ("G[0,12) (F[0,3) A & F[0,3) B)", 14),
    ("a U[0,4) F[0,3) b", 6),
    ("F[1,3) a | G[0,6) b", 6),
    ("G[0,10) (a -> F[0,5) b)", 14),
    ("a <-> G[3,4) b", 4),
]


@pytest.mark.parametrize(("text", "expected"), HRZ)
def test_hrz_by_hand(text, expected):
    assert hrz(parse(text)) == expected
    assert stlc.hrz(parse(text)) == expected


def test_case_studies_horizons_and_tau():
    reach = stlc.load_spec("specs/reach.stl")["reach"]
    r = reach.require_fragment()
    assert (r.outer, r.H, r.hrz_inner, reach.hrz, reach.tau(2), r.last) == ("F", 12, 2, 13, 4, 12)
    patrol = stlc.load_spec("specs/patrol.stl")["patrol"]
    p = patrol.require_fragment()
    assert (p.outer, p.H, p.hrz_inner, patrol.hrz, patrol.tau(1)) == ("G", 12, 3, 14, 4)
    assert patrol.signals == ("x", "y") and patrol.predicates == ("A", "B")
    assert stlc.to_text(p.inner) == "F[0,3) A & F[0,3) B"
    assert stlc.to_text(p.inner_expanded).startswith("F[0,3) (1 < x < 2")


@pytest.mark.parametrize(
    ("text", "message", "column"),
    [
        ("F[2,5) a", "must start at 0", 1),
        ("a U[0,5) b", "until cannot be the outer operator", 3),
        ("F[0,5) a & G[0,5) b", "found '&' at the top", 10),
        ("!F[0,5) a", "found '!' at the top", 1),
        ("x > 1", "found 'a comparison' at the top", 1),
    ],
)
def test_non_fragment_formulas_are_classified(text, message, column):
    f = stlc.loads_spec(text).select()
    assert f.fragment is None
    with pytest.raises(FragmentError, match=message) as info:
        f.require_fragment()
    assert info.value.location.column == column


def test_outer_through_a_predicate():
    f = stlc.loads_spec("pred reach := F[0,10) (x > 1)\nspec s := reach").select()
    frag = f.require_fragment()
    assert (frag.outer, frag.H, f.hrz) == ("F", 10, 10)


@pytest.mark.parametrize(
    ("text", "message", "line", "column", "hint"),
    [
        ("signal x\nspec s := F[0,3) z > 1", "unknown signal 'z'", 2, 18, "signal z"),
        ("signal xpos\nspec s := F[0,3) xps > 1", "unknown signal 'xps'", 2, 18, "xpos"),
        ("signal F", "'F' is a keyword", 1, 8, ""),
        ("pred in := x > 1", "'in' is a keyword", 1, 1, ""),
        ("signal x\nsignal x", "already declared at 1:8", 2, 8, ""),
        ("pred A := x > 0\nspec A := F[0,2) A", "already declared", 2, 1, ""),
        ("pred A := B\npred B := A\nspec s := A", "refers to itself (A -> B -> A)", 1, 1, ""),
        ("pred A := x > 1\nspec s := A > 1", "is a formula, not a signal", 2, 11, ""),
        ("spec s := x > 1\nspec t := F[0,2) s", "'s' is a spec", 2, 18, "pred s"),
    ],
)
def test_name_errors(text, message, line, column, hint):
    with pytest.raises(SpecError) as info:
        stlc.loads_spec(text, "f.stl")
    err = info.value
    assert message in err.message
    assert (err.location.line, err.location.column) == (line, column)
    assert hint in err.hint


def test_warnings_unused_and_free_atoms_with_did_you_mean():
    spec = stlc.loads_spec(
        "signal x, y\npred Goal := x > 1\npred Unused := y > 0\nspec s := F[0,3) Gaol\n", "w.stl"
    )
    messages = [w.message for w in spec.warnings]
    assert any("'Gaol' is not declared" in m for m in messages)
    assert any(w.hint == "did you mean 'Goal'?" for w in spec.warnings)
    assert any("predicate 'Unused' is declared but never used" in m for m in messages)
    assert any("signal 'y' is declared but never used" in m for m in messages)
    assert str(spec.warnings[0]).startswith("w.stl:4:18: warning:")


def test_bare_formula_with_free_names_is_legal_and_silent():
    spec = stlc.loads_spec("F[0,3) (x > 0.5) & A")
    assert spec.warnings == ()
    assert spec.select().name == "main"
    assert spec.select().signals == ("A", "x")


def test_select_errors():
    spec = stlc.loads_spec("spec reach := F[0,2) a\nspec patrol := G[0,2) a")
    with pytest.raises(SpecError, match="defines 2 formulas"):
        spec.select()
    with pytest.raises(SpecError, match="no formula named 'reech'") as info:
        spec.select("reech")
    assert info.value.hint == "did you mean 'reach'?"


def test_tau_needs_a_valid_delta():
    f = stlc.load_spec("specs/reach.stl")["reach"]
    with pytest.raises(StlcError, match="delta"):
        f.tau(-1)


def test_missing_file_is_an_stlc_error():
    with pytest.raises(StlcError, match="cannot read spec file"):
        stlc.load_spec("no/such/file.stl")


@pytest.mark.parametrize("path", SPECS, ids=[p.name for p in SPECS])
def test_every_bundled_spec_checks_clean(path):
    spec = stlc.load_spec(path)
    assert spec.warnings == ()
    assert len(spec.formulas) >= 1
    assert path.read_text().startswith("#"), "each spec starts with a header comment"


def test_bundled_specs_cover_the_case_studies_and_more():
    names = {p.stem for p in SPECS}
    assert {"reach", "patrol", "reach_avoid", "sequence", "settle"} <= names


def test_exponential_predicate_sharing_is_refused_quickly():
    """p_i := p_{i-1} & p_{i-1} inlines to 2^60 nodes: refused at the first too-large one."""
    lines = ["signal x", "pred p0 := x > 0"]
    lines += [f"pred p{i} := p{i - 1} & p{i - 1}" for i in range(1, 60)]
    lines.append("spec s := F[0,2) p59")
    with pytest.raises(SpecError, match="has 131071 nodes") as info:
        stlc.loads_spec("\n".join(lines))
    assert info.value.location.line == 18  # p16, the first above MAX_NODES = 100,000


def test_long_predicate_chains_in_any_order():
    """Predicates declared after their users expand without recursion; depth is still bounded."""
    ok = ["signal x", *[f"pred p{i} := F[0,2) p{i - 1}" for i in range(250, 0, -1)]]
    ok += ["pred p0 := x > 0", "spec s := F[0,2) p250"]
    assert stlc.loads_spec("\n".join(ok)).select().hrz == 252
    deep = ["signal x", *[f"pred p{i} := !p{i - 1}" for i in range(1999, 0, -1)]]
    deep += ["pred p0 := x > 0", "spec s := F[0,2) p1999"]
    with pytest.raises(SpecError, match="nests more than 300 levels"):
        stlc.loads_spec("\n".join(deep))


def test_cycles_through_several_predicates():
    with pytest.raises(SpecError, match=r"refers to itself \(A -> B -> C -> A\)"):
        stlc.loads_spec("pred A := B\npred B := C\npred C := A\nspec s := A")
