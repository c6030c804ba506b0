# Overlay of plant.yaml (a further --params-file): the driver and the electronic differential
# run every control tick (tv_s = tc_s) instead of every 10 ms, as in the rig's first topic
# contract. With it the graph and the composed runner give the data of that contract, bit for
# bit; the DTNC training recipe (python -m ev_rig.train dtnc) makes its DTC bags with it, so
# the shipped weights are reproducible from the data they were trained on.
plant:
  ros__parameters:
    sim:
      tv_s: 0.001
