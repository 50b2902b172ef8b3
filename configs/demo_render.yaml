# python -m proact.demo render: stick-figure renders of corpus clips.
data: data
out: outputs/demo/clips
