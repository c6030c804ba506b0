# Overlay of controllers.yaml (a further --params-file): the DTC family's laws act on the
# samples of the period before the one they switch in, the one-period computation delay of a
# DSP that samples at the period's start and updates its PWM at the next
# (ev_controllers.dtc.delay_samples). The default (0) is the paper's ideal: the law acts on
# the samples of the very period it switches in, which no processor can do.
/**/inverter_controller:
  ros__parameters:
    dtc:
      sample_delay_periods: 1
