"""The second bad-input corpus: the surface added after the first (maps, sensors, SE(2)
robots, several targets, teams, recorded and reacting targets, the keep-the-target policies,
the command line's options and the files it reads), each case run under a time and memory cap
and classified (:mod:`.run`)."""
