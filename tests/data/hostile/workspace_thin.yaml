# A valid corridor 3.2 m wide and 100 km long: the plot asked for a 1632 x 35,000,000
# pixel image and the run ended in a traceback. The figure's size is clamped.
# args: run {file} --engine kinematic --no-record --quiet --out {out}
# exit: 0
# expect: Plot: paths.png
name: thin
workspace: [3.2, 100000]
robots:
  - {start: [1.6, 5], target: [1.6, 40]}
simulation: {duration: 2}
