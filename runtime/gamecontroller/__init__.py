"""The RoboCup SPL GameController on the robot side (issue #15): the wire protocol
(`packets`, versions 7 and 18 with return packets 1 and 4) and the receiver that turns packets
and the chest button / foot bumpers into the gcm tables (`receiver`)."""
