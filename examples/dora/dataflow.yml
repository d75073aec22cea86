# A leader and a follower, both simulated SO-101s (the armctl node with --port sim).
# The leader (torque off, moved by hand on a real arm) reports its joints at 50 Hz; the
# follower streams them through its own safety chain and watchdog. Target inputs keep only
# the newest event (queue_size: 1): dora drops the oldest when a queue is full.
#   dora run examples/dora/dataflow.yml --stop-after 5s
nodes:
  - id: leader
    path: armctl_node.py
    args: --config so101 --role leader --sim-start 0.3,-0.8,0.9,0.9,0.2
    inputs:
      tick: dora/timer/millis/20
    outputs:
      - joints
      - pose

  - id: follower
    path: armctl_node.py
    args: --config so101 --role follower
    inputs:
      tick: dora/timer/millis/20
      joints:
        source: leader/joints
        queue_size: 1
    outputs:
      - joints
      - pose
      - status
