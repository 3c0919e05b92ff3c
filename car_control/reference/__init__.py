"""References: what a strategy follows, how it is built and what it is made of (pure).

- :mod:`~car_control.reference.kinds`: the kinds (trajectory, path, goal) and the one table of
  what each is (topic, builder, scenario keys); :func:`~car_control.reference.kinds.build_reference`.
- :mod:`~car_control.reference.types`: the data types (flat-output sample, trajectory protocol, goal).
- :mod:`~car_control.reference.builder`: each kind built from a scenario's description.
- :mod:`~car_control.reference.flat_output`: (21)-(24), the reference state and inputs of a flat
  output, and a curve driven by a timing law (rest to rest).
- :mod:`~car_control.reference.trajectory`, :mod:`~car_control.reference.curve_trajectory`: the
  table form of a trajectory, eager and lazy.
- :mod:`~car_control.reference.path`: sampled paths (geometry, projection, cusps);
  :mod:`~car_control.reference.path_coordinates`: path coordinates (14), their chained form (15),
  and a follower's projection step by step (the tracker).
- :mod:`~car_control.reference.spec`: the ``reference_spec`` text that describes a trajectory.

Their ROS messages are in :mod:`car_control.nodes.reference_wire`.
"""
