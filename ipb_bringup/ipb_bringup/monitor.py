"""The launcher's own view of the graph: the latest sample and command, for the status line."""
import collections
import threading
import time


class Monitor:
    """Subscribes to the measurement and command in this process for the status line."""

    def __init__(self):
        import rclpy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64
        from ipb_msgs import contract, qos

        import rclpy.executors
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # the launcher's own handlers stop
        self.rclpy = rclpy
        self.node = rclpy.create_node("ipb_bringup_monitor")
        self.state = None
        self.volts = float("nan")
        self.commands = 0
        self.marks = collections.deque(maxlen=64)  # (wall, sample time) twice a second
        self.node.create_subscription(JointState, contract.JOINT_STATES, self._on_js, qos.SENSOR)
        self.node.create_subscription(Float64, contract.MOTOR_VOLTAGE, self._on_v, qos.COMMAND)
        # A spinning thread keeps up with 500 Hz; a spin_once loop would not.
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_js(self, msg):
        self.state = (msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, msg.position[0],
                      msg.position[1])

    def _on_v(self, msg):
        self.volts = msg.data
        self.commands += 1

    def factor(self):
        """Sample seconds per wall second over the last ~2 s (nan until known)."""
        now = time.monotonic()
        if self.state is not None and (not self.marks or now - self.marks[-1][0] >= 0.25):
            self.marks.append((now, self.state[0]))
        recent = [m for m in self.marks if now - m[0] <= 2.0]
        if len(recent) < 2 or recent[-1][0] <= recent[0][0]:
            return float("nan")
        return (recent[-1][1] - recent[0][1]) / (recent[-1][0] - recent[0][0])

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # shutdown while spinning
            pass

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown()
        self.thread.join(timeout=2.0)
