"""The Ant task suite: move primitives for one ant (``AntMove*-v0``) and two ants pushing a box (``AntPush-v0``)."""
