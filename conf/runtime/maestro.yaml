# A Pololu Maestro (compact protocol): servos on channels 0/1, the laser on channel 2 set up
# as an Output in the Maestro Control Center (and a serial timeout, so it goes low if the
# host dies). Command port: /dev/ttyACM0 on Linux.
defaults:
  - default
  - _self_
serial_url: /dev/ttyACM0
protocol: maestro
