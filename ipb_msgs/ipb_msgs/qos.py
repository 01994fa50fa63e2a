"""QoS profiles of the ipb topics.

Sensor streams are best-effort with a short queue (a late sample is worse than
a lost one); commands are reliable with depth 1 (only the newest voltage
matters, but it must arrive); latched facts (calibration results, limit
switches) are transient-local so late joiners get the last value.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: What the recorder subscribes best-effort streams with (reliable would refuse a
#: best-effort publisher); a deep queue, so a recorder stall of a few seconds loses nothing.
RECORD = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
#: ... and topics whose publishers are all reliable (the motor command): nothing dropped.
RECORD_RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
