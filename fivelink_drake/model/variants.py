"""The model variants of the fidelity study (`analysis.truth.fidelity`), as changes to the literal model.

Each is also a `--model NAME` of every command (`model.spec.load_model` falls back to this table
when models/NAME.toml does not exist).

Each entry: name -> (changes to model-file keys, why the reading is plausible). The readings
come from what the paper leaves open (NOTES.md of the reproduction; docs/fidelity.md): which
end of a link Table I's COM distance is measured from, the angle conventions, Table II's column
order, Table III's set numbering, eq. 10's switch, actuator limits and the failure set. The
``recalled_com`` entry (formerly ``rabbit_com``) holds COM offsets once recalled as RABBIT's
(torso 0.20 m above the hip, femur 0.163 m below the hip, tibia 0.128 m below the knee). They are
not RABBIT's: RABBIT's published model (Westervelt et al. 2007, as FROST's five_link_walker.urdf
has it) holds exactly Table I's literal centres of mass, i.e. the ``literal`` entry
(docs/fidelity.md, "Correction"). The entry is kept, under a name that claims no source, because
the fidelity study's results were measured on it.
"""
from __future__ import annotations

import tomllib

from .parameters import MODELS_DIR

# Table III's two sets as models/literal.toml tabulates them (deg), for "sets_swapped"
SET_1, SET_2 = (tomllib.loads((MODELS_DIR / "literal.toml").read_text())["table_iii"][c] for c in ("1", "2"))

VARIANTS = {
    "literal": ({}, "the shipped reading (COMs from the proximal joint)"),
    "tip_from_foot": ({"com_from.tip": "foot"}, "tip COM 0.24 m above the foot (0.16 m below the knee)"),
    "femur_from_knee": ({"com_from.femur": "knee"}, "femur COM 0.11 m above the knee (0.29 m below the hip)"),
    "both_distal": ({"com_from.tip": "foot", "com_from.femur": "knee"}, "both leg COMs from the distal joint"),
    "torso_from_top": ({"com_from.torso": "top"}, "torso COM 0.24 m below the head (0.39 m above the hip)"),
    "recalled_com": ({"table_i.c_torso": 0.20, "table_i.c_femur": 0.163, "table_i.c_tip": 0.128},
                     "COM offsets recalled as RABBIT's, which they are not (RABBIT's are the literal ones)"),
    "sets_swapped": ({"table_iii.1": SET_2, "table_iii.2": SET_1},
                     "Table III's sets numbered the other way (controller 1 = set 2)"),
    "gains_reversed": ({"table_ii.columns": ["q5", "q4", "q3", "q2"]},
                       "Table II's columns in the order q5 q4 q3 q2 (k = 25 on q2)"),
    "q4_foot_passes": ({"control.q4_switch": "swing_foot_passes"},
                       "eq. 10's switch when the swing foot passes the stance foot"),
    "torque_200": ({"control.torque_limit": 200.0}, "actuators saturate at 200 N m (Fig. 3's axis)"),
    "torso_cw": ({"convention.torso_sign": "cw"}, "q5 measured clockwise (Table III's -60° leans back)"),
    "knee_cw": ({"convention.knee_sign": "cw"}, "knee angles measured clockwise (q4_ref1 = -45° bends forward)"),
    "paper_fit": ({"table_i.c_tip": 0.18},
                  "the tip COM 0.18 m below the knee: the search's best point (all four Table V rows within 2x)"),
    "friction_fails": ({"failures.friction": True}, "a stance foot needing more than µs = 0.7 slips (fails)"),
    "scuff_fails": ({"failures.scuff": True}, "the swing foot below the ground before arming fails"),
}

