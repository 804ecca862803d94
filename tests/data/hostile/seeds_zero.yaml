# --seeds 0.
# args: sweep {file} --out {out} --seeds 0
# exit: 2
# expect: argument --seeds: found 0, expected an integer >= 1
name: seeds
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
