# --connect to a viewer that is not there (a traceback after the whole run).
# args: run {file} --engine kinematic --out {out} --quiet --connect rerun+http://127.0.0.1:9/proxy
# exit: 2
# expect: --connect: no rerun viewer is listening at rerun+http://127.0.0.1:9/proxy
name: connect
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
