# A wheel of 1e300 m (the car's geometry overflowed, an OverflowError traceback).
# args: check {file}
# exit: 2
# expect: physics.wheel_radius: found 1e+300, expected a value <= 10
name: big-wheel
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
physics: {wheel_radius: 1.0e300}
