# A rest-check tick of 1 ns: 4 x 10^9 ticks.
# args: check {file}
# exit: 2
# expect: simulation.dt: found 1e-09 s
# expect: expected at most 1000000 (limits.ticks
name: tiny-dt
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4, dt: 1.0e-9}
