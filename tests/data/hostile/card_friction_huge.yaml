# characterize at a friction of 10^308: it ran every trial, then divided by zero drawing
# the card (exit 1, a traceback). Each --friction is checked as physics.friction[0] is.
# args: characterize {file} --friction 1e308 --out {out}
# exit: 2
# expect: lbcs-harness characterize: --friction: found 1e+308, expected a value <= 5 (the range of physics.friction[0])
name: card-friction
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12]}
