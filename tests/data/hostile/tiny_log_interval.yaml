# A log interval of 10 ns would log 4 x 10^8 rows (GBs before a MemoryError).
# args: check {file}
# exit: 2
# expect: simulation.log_interval: found 1e-08 s
# expect: expected at most 200000 (limits.rows
name: tiny-log
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4, log_interval: 1.0e-8}
