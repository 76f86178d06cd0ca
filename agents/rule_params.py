"""The settings of a rule-based policy (:mod:`agents.rule_based`) as named fields: the one
declaration of its options (other readings of the paper's pseudo-code, for ablations) in
:data:`OPTION_SPECS`, from which the policy's keyword arguments, the :class:`RuleParams` fields
the compiled decision rules read, their reading constants and the docs all come; a policy keeps
its RuleParams as a float64 row, read through the field names only (a compiled kernel cannot take
a record of scalars into its parallel loops).
"""

from __future__ import annotations

from typing import NamedTuple, get_type_hints

import numpy as np
from numba import njit


class Option(NamedTuple):
    """One named option: another reading of the paper's pseudo-code beyond SPEC section 4 (for
    ablations). ``readings``: its values, the SPEC's first (the default); ``field``: the
    :class:`RuleParams` field it sets, which holds the reading's index in ``readings``, or, when
    ``true_for`` names a reading, a bool that is True for that reading only; ``doc``: what the
    readings mean."""

    readings: tuple[str, ...]
    field: str
    true_for: str | None
    doc: str


# THE declaration of the options: RuleBasedPolicy's keyword arguments, the RuleParams fields
# the decision rules read (and the reading constants below), and the docs all come from it.
OPTION_SPECS: dict[str, Option] = {
    "affinity_distance": Option(("abs", "squared", "literal"), "affinity_distance", None,
                                'Alg. 3 line 7 "Pi_m * exp(- x_n - x_m)": |x_n - x_m| / s, '
                                "((x_n - x_m) / s)^2, or the literal (x_n + x_m) / s"),
    "affinity_condition": Option(("raw", "biased"), "affinity_biased", "biased",
                                 "Alg. 3 line 6: copy when the raw max Pi_m beats Pi_n, or when the "
                                 "biased max beats Pi_n biased the same way (factor 1 for abs / "
                                 "squared)"),
    "biobjective_choice": Option(("uniform", "nearest", "best"), "biobjective_choice", None,
                                 "Alg. 4 line 38: uniform over the candidates (one draw), the "
                                 "candidate genome nearest to x_n, or the candidate with the highest "
                                 "Pi_m (no draw; first slot on ties)"),
    "biobjective_flip": Option(("on", "off"), "biobjective_no_flip", "off",
                               "Alg. 4 lines 29-30: flip y_n when Delta_fitness < 0 and y_n = y_Mode "
                               '("on"), or never'),
    "mode_tie": Option(("own", "first", "lowest"), "mode_tie", None,
                       "Alg. 4 line 22: a y_Mode tie goes to the robot's own y_n, to the first inbox "
                       "slot's y (own y_n with an empty inbox), or to -1 (the lowest value)"),
}
OPTIONS: dict[str, tuple[str, ...]] = {name: o.readings for name, o in OPTION_SPECS.items()}


class RuleParams(NamedTuple):
    """A :class:`agents.rule_based.RuleBasedPolicy`'s settings, as its compiled decision rules
    (:func:`agents.rule_based.act_env`) read them: the rule, its
    mutation, then one field per option of :data:`OPTION_SPECS` (its ``field``). A policy keeps
    them as a float64 row in field order (:func:`rule_params_row`; a compiled kernel cannot take
    a record of scalars into its parallel loops) that is read through the names only
    (:data:`RULE_SLOTS`, :func:`rule_params_of`)."""

    code: int  # the decision rule, RULES[name].code
    sigma: float  # mutation std, genome units
    clip: bool  # mutation="clip" (else the truncated normal)
    affinity_scale: float  # genome distance scale of the affinity factor
    affinity_distance: int  # DIST_ABS, DIST_SQUARED or DIST_LITERAL
    affinity_biased: bool  # affinity_condition="biased" (else "raw")
    biobjective_choice: int  # CHOICE_UNIFORM, CHOICE_NEAREST or CHOICE_BEST
    biobjective_no_flip: bool  # biobjective_flip="off": y_n is never flipped on lines 29-30
    mode_tie: int  # TIE_OWN, TIE_FIRST or TIE_LOWEST


RULE_FIELDS = ("code", "sigma", "clip", "affinity_scale")  # the RuleParams fields of no option
N_RULE_PARAMS = len(RuleParams._fields)
RULE_SLOTS = RuleParams(*range(N_RULE_PARAMS))  # each field's slot in a row, by name


def reading_index(option: str, reading: str) -> int:
    """Index of ``reading`` among the readings of ``option`` (what its int field holds)."""
    return OPTION_SPECS[option].readings.index(reading)


# the readings that the decision rules compare int option fields with (compile-time constants)
DIST_ABS, DIST_SQUARED, DIST_LITERAL = (reading_index("affinity_distance", r)
                                        for r in ("abs", "squared", "literal"))
CHOICE_UNIFORM, CHOICE_NEAREST, CHOICE_BEST = (reading_index("biobjective_choice", r)
                                               for r in ("uniform", "nearest", "best"))
TIE_OWN, TIE_FIRST, TIE_LOWEST = (reading_index("mode_tie", r) for r in ("own", "first", "lowest"))


def check_option_specs() -> None:
    """Raise ValueError unless :data:`OPTION_SPECS` and :class:`RuleParams` agree: every option
    sets its own field, the option fields and :data:`RULE_FIELDS` are all RuleParams fields, and
    a bool field has two readings, True for the one that is not the default."""
    fields = [o.field for o in OPTION_SPECS.values()]
    if len(set(fields)) != len(fields) or (*RULE_FIELDS, *fields) != RuleParams._fields:
        raise ValueError(f"OPTION_SPECS fields {fields} and RuleParams fields {RuleParams._fields} "
                         "differ (RuleParams: the RULE_FIELDS, then one field per option, in order)")
    for name, o in OPTION_SPECS.items():
        kind = get_type_hints(RuleParams)[o.field]
        if (o.true_for is None) != (kind is int) or (o.true_for is not None and (
                len(o.readings) != 2 or o.true_for != o.readings[1])):
            raise ValueError(f"option {name!r}: field {o.field!r} ({kind.__name__}) must be an int "
                             "index, or a bool True for the second of two readings, got "
                             f"true_for={o.true_for!r}")


check_option_specs()


def rule_params(code: int, sigma: float, clip: bool, affinity_scale: float,
                options: dict[str, str]) -> RuleParams:
    """The :class:`RuleParams` of a rule and its options (a reading of each of OPTION_SPECS)."""
    values = {o.field: (options[name] == o.true_for if o.true_for is not None
                        else o.readings.index(options[name])) for name, o in OPTION_SPECS.items()}
    return RuleParams(code=int(code), sigma=float(sigma), clip=bool(clip),
                      affinity_scale=float(affinity_scale), **values)


def rule_params_row(prm: RuleParams) -> np.ndarray:
    """float64[N_RULE_PARAMS]: ``prm`` in field order (bools as 0 / 1), as :func:`rule_params_of`
    reads it."""
    return np.array([float(v) for v in prm], dtype=np.float64)


@njit(cache=True, _nrt=False)
def rule_params_of(row: np.ndarray) -> RuleParams:
    """The :class:`RuleParams` of a row written by :func:`rule_params_row`."""
    k = RULE_SLOTS
    return RuleParams(code=int(row[k.code]), sigma=row[k.sigma], clip=row[k.clip] != 0.0,
                      affinity_scale=row[k.affinity_scale],
                      affinity_distance=int(row[k.affinity_distance]),
                      affinity_biased=row[k.affinity_biased] != 0.0,
                      biobjective_choice=int(row[k.biobjective_choice]),
                      biobjective_no_flip=row[k.biobjective_no_flip] != 0.0,
                      mode_tie=int(row[k.mode_tie]))
