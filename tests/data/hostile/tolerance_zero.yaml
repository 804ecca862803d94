# Tolerances near 0 (the adaptive step shrank without end): refused, no step can meet them.
# args: check {file}
# exit: 2
# expect: simulation.rtol: found 1e-300, expected a value >= 1e-12
# expect: simulation.atol: found 1e-300, expected a value >= 1e-12
name: tolerance-zero
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4, rtol: 1.0e-300, atol: 1.0e-300}
