"""The vehicle card: what car a scenario runs, measured on standard manoeuvres.

``manoeuvres`` (the car alone on an empty floor, open-loop programs, batched),
``reference`` (CommonRoad's KS and ST models of the same car, from the optional
``commonroad-vehicle-models`` package), ``card`` (the manoeuvres and their numbers),
``report`` (card.json, card.md, PNG plots), ``stated`` (the lines a run folder and a
sweep report give about each car).
"""

from harness.card.card import Card, car_summary, characterize
from harness.card.report import write_card

__all__ = ["Card", "car_summary", "characterize", "write_card"]
