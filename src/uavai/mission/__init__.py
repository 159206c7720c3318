"""Missions in flight: the time-slotted simulator with events and online replanning
(:mod:`.simulator`) and its animation (:mod:`.animation`)."""
