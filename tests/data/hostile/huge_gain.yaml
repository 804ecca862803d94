# A wall gain of 1e300: the controller's first evaluation overflows; the run fails at
# once instead of taking steps of 0 s forever, as an error (the numbers overflowed, no dynamics).
# args: run {file} --engine kinematic --no-record --quiet --out {out}
# exit: 1
# expect: kinematic: error, ended early: the plant diverged at t = 0.000 s
name: huge-gain
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
lbcs: {gains: {walls: 1.0e300}}
simulation: {duration: 4}
