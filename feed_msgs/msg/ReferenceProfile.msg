# A reference waveform for the feed axis to follow. The controller generates the reference from
# it at its own loop rate. Units are SI (REP 103).
#
# r(t) = offset                                                   waveform "hold"
# r(t) = offset + amplitude                                       waveform "step"
# r(t) = offset + amplitude * min(t / duration, 1)                waveform "ramp"
# r(t) = offset + amplitude * sin(2 pi frequency t + phase)       waveform "sine"
# with t the time since the profile was received (or header.stamp, if it is later and non-zero).

# header.stamp: when the profile starts [s]; zero = on receipt. header.frame_id: informative.
std_msgs/Header header

# One of: hold, step, ramp, sine.
string waveform

# Amplitude of the waveform [m] (step height, ramp travel, sine amplitude).
float64 amplitude

# Frequency of the sine [Hz]; ignored by the other waveforms.
float64 frequency

# Offset added to the waveform [m] (the hold position).
float64 offset

# Phase of the sine at t = 0 [rad]; ignored by the other waveforms.
float64 phase

# Ramp time [s]: the time a ramp takes to travel its amplitude; ignored by the other waveforms.
float64 duration
