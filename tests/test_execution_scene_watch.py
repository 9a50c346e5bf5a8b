"""Situation awareness while acting: a ring that appears or is moved by someone else stops
the plan at the next confirmed frame; flickers, held rings and the plan's own rings do not."""

from __future__ import annotations

from dataclasses import dataclass, field

from autosurg.execution.scene_watch import CONFIRM_FRAMES, SceneWatch


@dataclass
class FakeSA:
    """The Situation queries SceneWatch uses: visible rings, their pegs, holders."""

    visible_rings: dict[str, str | None] = field(default_factory=dict)  # colour -> peg
    held: dict[str, str] = field(default_factory=dict)  # colour -> arm

    def known_rings(self):
        return sorted(set(self.visible_rings) | set(self.held))

    def visible(self, c):
        return c in self.visible_rings

    def holder(self, c):
        return self.held.get(c)

    def ring_peg(self, c):
        return self.visible_rings.get(c)


def test_a_ring_that_appears_is_reported_after_the_confirming_frames():
    sa = FakeSA({"red": "grey1"})
    watch = SceneWatch.of(sa)
    sa.visible_rings["green"] = "grey3"
    changes = [watch.update(sa, 5.0 + 0.1 * k, touched=()) for k in range(CONFIRM_FRAMES)]
    assert changes[:-1] == [None] * (CONFIRM_FRAMES - 1)
    change = changes[-1]
    assert (change.kind, change.ring, change.first_seen) == ("ring_appeared", "green", 5.0)
    assert "appeared on the grey3 peg" in change.message and "re-plans" in change.decision


def test_a_single_false_sighting_does_not_stop_the_plan():
    sa = FakeSA({"red": "grey1"})
    watch = SceneWatch.of(sa)
    sa.visible_rings["blue"] = None
    assert watch.update(sa, 1.0, ()) is None
    del sa.visible_rings["blue"]
    assert watch.update(sa, 1.1, ()) is None
    sa.visible_rings["blue"] = None
    assert watch.update(sa, 1.2, ()) is None  # the streak started again


def test_a_ring_moved_by_someone_else_changes_its_goal_but_the_plans_own_rings_do_not():
    sa = FakeSA({"red": "grey1", "blue": None})
    watch = SceneWatch.of(sa)
    sa.visible_rings["blue"] = "blue"  # someone put blue on its peg
    sa.visible_rings["red"] = None  # the plan took red off grey1
    for k in range(CONFIRM_FRAMES - 1):
        assert watch.update(sa, 2.0 + k, touched={"red"}) is None
    change = watch.update(sa, 9.0, touched={"red"})
    assert (change.kind, change.ring) == ("goal_changed", "blue")
    assert "off the pegs when the plan was made, is now on the blue peg" in change.message


def test_held_rings_and_rings_hidden_by_the_arms_are_not_changes():
    sa = FakeSA({"red": "grey1", "yellow": None})
    watch = SceneWatch.of(sa)
    del sa.visible_rings["yellow"]  # occluded by an arm: not a change
    sa.held["green"] = "psm2"  # a ring seen only in a hand is the plan's business
    for k in range(3):
        assert watch.update(sa, float(k), ()) is None
    sa.visible_rings["yellow"] = None  # seen again where it was
    del sa.held["green"]
    sa.visible_rings["green"] = None  # released: it was known, held
    for k in range(3):
        assert watch.update(sa, 3.0 + k, ()) is None


def test_a_ring_held_at_the_plan_and_released_onto_a_peg_is_the_plans_own_move():
    # release(psm1) does not name the ring: holding it is what makes it the plan's
    sa = FakeSA({"blue": None}, held={"red": "psm1"})
    watch = SceneWatch.of(sa)
    del sa.held["red"]
    sa.visible_rings["red"] = "red"
    for k in range(3):
        assert watch.update(sa, float(k), ()) is None
