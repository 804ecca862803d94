# A control period of 1000 s in a 5 s scenario (it simulated 1000 s).
# args: check {file}
# exit: 2
# expect: physics.control_period: found 1000 s, expected at most simulation.duration = 5 s
name: long-period
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 5}
physics: {control_period: 1000}
