"""The paper ("Magnasketch Drone Control", CMU) replayed: its way of flying on the simulator
(:mod:`.fly`), its six real flights (:mod:`.flights`), its plans against ours (:mod:`.plans`), and
its methods against ours on the same drawings (:mod:`.comparison`)."""
