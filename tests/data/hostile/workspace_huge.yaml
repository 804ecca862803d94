# A workspace of 1e308 m (the plot overflowed).
# args: check {file}
# exit: 2
# expect: workspace[0]: found 1e+308, expected a value <= 100000
name: huge
workspace: [1.0e308, 30]
robots:
  - {start: [5, 5], target: [20, 12]}
