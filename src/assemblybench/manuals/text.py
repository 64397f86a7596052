"""One instruction sentence per step from its `StepGeometry`, in varied wording.

Each clause (the verb phrase for the relation, the approach side, the twist)
has several phrasings; a seeded generator picks one, so a manual does not read
as one template and the same seed always gives the same text. A part that
repeats an earlier part's group is "another <name>".
"""

from __future__ import annotations

import re

import numpy as np

from .step_geometry import StepGeometry

FIRST_STEP = [
    "Place {part} on the work surface.",
    "Start by laying {part} on a flat work surface.",
    "Put {part} down on the work surface to begin.",
    "Begin with {part}, placed on a clean, flat surface.",
]
SIDE_WORDS = {
    "above": ["from above", "from the top"],
    "below": ["from below", "from underneath"],
    "left": ["from the left side", "from the left"],
    "right": ["from the right side", "from the right"],
    "front": ["from the front", "from the front side"],
    "behind": ["from behind", "from the back"],
}
RELATION = {
    "onto": [
        "Lower {part} onto {target} {side}.",
        "Place {part} onto {target}, bringing it in {side}.",
        "{Side}, set {part} onto {target}.",
        "Fit {part} onto {target} {side}.",
    ],
    "to": [
        "Attach {part} to {target} {side}.",
        "Bring {part} in {side} and fit it against {target}.",
        "{Side}, join {part} to {target}.",
        "Mount {part} on {target}, moving it in {side}.",
    ],
    "into": [
        "Insert {part} into {target} {side}.",
        "Push {part} into {target} {side}.",
        "{Side}, slide {part} into {target}.",
        "Fit {part} into {target}, inserting it {side}.",
    ],
    "through": [
        "Pass {part} through the hole in {target} {side}.",
        "Slide {part} through {target} {side}.",
        "{Side}, push {part} all the way through {target}.",
        "Insert {part} {side} so that it goes through {target}.",
    ],
    "next to": [
        "Place {part} next to {target}, bringing it in {side}.",
        "Position {part} beside {target} {side}.",
        "{Side}, set {part} down next to {target}.",
    ],
}
IN_PLACE = [
    "Fit {part} {relation_word} {target}.",
    "Set {part} in place {relation_word} {target}.",
]
RELATION_WORD = {"onto": "onto", "to": "against", "into": "into", "through": "through", "next to": "next to"}
TWIST = [
    " while turning it {amount} {sense}",
    ", turning it {amount} {sense}",
    ", rotating it {amount} {sense} as it goes in",
]
TWIST_CAMERA = [
    ", rotating it {amount} {sense} as seen in the picture",
    ", and turn it {amount} {sense} as seen in the picture",
]
TURN_WORDS = [(45, "an eighth of a turn"), (90, "a quarter turn"), (180, "half a turn"), (270, "three quarters of a turn"), (360, "a full turn")]


def turn_amount(degrees: float) -> str:
    """Manual words for a turn of `degrees` (unsigned): the nearest common fraction
    within 12 %, whole turns beyond one, else "about N degrees"."""
    d = abs(degrees)
    for ref, words in TURN_WORDS:
        if abs(d - ref) <= 0.12 * ref:
            return words
    turns = d / 360
    if turns > 1.5 and abs(turns - round(turns)) <= 0.12:
        return f"{int(round(turns))} full turns"
    return f"about {int(round(d / 5) * 5)} degrees"


def noun_phrase(name: str, repeat: bool = False) -> str:
    """"the plate", "another plate"; lettered names go without article ("panel A");
    a phrase that already starts with "the " is kept."""
    if name.startswith("the "):
        return name
    if re.search(r" [A-Z]$", name):
        return f"another {name}" if repeat else name
    return f"another {name}" if repeat else f"the {name}"


def _join(names: list[str]) -> str:
    names = list(dict.fromkeys(names))  # two placed parts of one group read as one
    phrases = [noun_phrase(n) for n in names]
    return phrases[0] if len(phrases) == 1 else ", ".join(phrases[:-1]) + " and " + phrases[-1]


def step_sentence(geo: StepGeometry, part_name: str, target_names: list[str], rng: np.random.Generator, repeat: bool = False) -> str:
    """The instruction for one step. `repeat`: an earlier step placed a part of the same group."""
    part = noun_phrase(part_name, repeat)

    def pick(options):
        return options[int(rng.integers(len(options)))]

    if geo.step == 0 or not geo.targets:
        text = pick(FIRST_STEP).format(part=noun_phrase(part_name))
        return text[0].upper() + text[1:]
    target = _join(target_names)
    if geo.approach is None:
        sentence = pick(IN_PLACE).format(part=part, target=target, relation_word=RELATION_WORD[geo.relation])
    else:
        side = pick(SIDE_WORDS[geo.approach])
        sentence = pick(RELATION[geo.relation]).format(part=part, target=target, side=side, Side=side[0].upper() + side[1:])
    if abs(geo.twist_deg) > 0:
        sense = "clockwise" if geo.twist_deg > 0 else "counterclockwise"
        clause = pick(TWIST if geo.twist_reference == "motion" else TWIST_CAMERA)
        sentence = sentence[:-1] + clause.format(amount=turn_amount(geo.twist_deg), sense=sense) + "."
    return sentence[0].upper() + sentence[1:]
