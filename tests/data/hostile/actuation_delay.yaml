# An actuation delay of 10^300 s (a queue of 10^301 commands).
# args: check {file}
# exit: 2
# expect: physics.actuation_delay: found 1e+300 s, expected at most simulation.duration = 4 s
name: delay
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4}
physics: {actuation_delay: 1.0e300}
