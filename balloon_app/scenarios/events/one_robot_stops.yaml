# One robot of paper_six_robots stops dead mid-run: its wheels are held from 12 s (in the middle of the move
# between the 10 s and 15 s waypoints) to the end, whatever it is commanded (Ugv.fmu's input hold). Also
# loadable by libcosim's scenario manager.
#   cosim run paper_six_robots --out out/stop --events balloon_app/scenarios/events/one_robot_stops.yaml
defaults:
  model: ugv4
  action: override
events:
  - time: 12.0
    variable: hold
    value: true
end: 40.0
