# A log interval longer than the run.
# args: check {file}
# exit: 2
# expect: simulation.log_interval: found 10 s, expected at most simulation.duration = 5 s
name: long-log
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 5, log_interval: 10}
