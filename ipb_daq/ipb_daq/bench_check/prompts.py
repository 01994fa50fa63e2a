"""Where a hand is needed: the prompts of the bench check and who answers them.

Each hand action has a text for the student and a time the bench is
recorded while it happens.  :class:`AskStudent` prints the text and waits
for Enter while the telemetry keeps being read (so nothing is lost in the
port's buffer); :class:`HandPrompter` plays the action on an emulated hand
(:class:`FifoHand`: the pty emulator's ``--hand-fifo``); :class:`NoHand`
skips the hand steps (``--hand skip``).
"""
import sys
import threading

from ipb_msgs.errors import UsageError

#: action -> (text for the student, bench seconds an emulated hand takes)
HAND_ACTIONS = {
    "turn": ("Turn the pendulum ONE full turn counter-clockwise as seen from the camera (the bob first "
             "swings towards +x, the right-hand switch), let it hang still, then press Enter.", 2.6),
    "lift": ("Lift the pendulum counter-clockwise to about 90 deg and hold it still; press Enter "
             "and let go at once.", 1.4),
    "stop": ("Stop the pendulum swinging with your hand, let it hang still, then press Enter.", 0.5),
    "press_left": ("Press the LEFT limit switch (the one at the -x end) by hand and keep it pressed while "
                   "you press Enter; then let go.", 1.2),
    "press_right": ("Press the RIGHT limit switch (the one at the +x end) by hand and keep it pressed while "
                    "you press Enter; then let go.", 1.2),
}
CONFIRM_TEXT = ("The motor will now move the cart between the limit switches. Track clear, pendulum "
                "hanging free, a hand on the supply switch?")


class Prompter:
    """Template: :meth:`hand` asks for a hand action, :meth:`confirm` for a yes/no before driving."""

    has_hand = True

    def hand(self, session, action):
        """Have ``action`` done while ``session`` keeps reading; True if it was done."""
        raise NotImplementedError

    def confirm(self, text):
        """True to go on."""
        raise NotImplementedError


class AskStudent(Prompter):
    """A student at the terminal. ``yes`` answers the confirmations without asking."""

    def __init__(self, yes=False, stream=None):
        self.yes = yes
        self.stream = stream or sys.stdin
        if not yes and not self.stream.isatty():
            raise UsageError("stdin is not a terminal: answer with --yes (and --hand skip or --hand-fifo)")

    def _wait_enter(self, session):
        done = threading.Event()
        thread = threading.Thread(target=lambda: (self.stream.readline(), done.set()), daemon=True)
        thread.start()
        while not done.is_set():
            session.idle(0.05)

    def hand(self, session, action):
        print(f"  >> {HAND_ACTIONS[action][0]}", flush=True)
        self._wait_enter(session)
        return True

    def confirm(self, text):
        if self.yes:
            print(f"  >> {text} (--yes)", flush=True)
            return True
        print(f"  >> {text} [y/N] ", end="", flush=True)
        return self.stream.readline().strip().lower() in ("y", "yes")


class HandPrompter(Prompter):
    """Template for an emulated hand: :meth:`act` starts the action; confirmations are yes."""

    def act(self, action):
        raise NotImplementedError

    def hand(self, session, action):
        self.act(action)
        session.idle(HAND_ACTIONS[action][1])
        return True

    def confirm(self, text):
        return True


class FifoHand(HandPrompter):
    """The pty emulator's hand: writes ``do ACTION`` lines into its ``--hand-fifo``."""

    def __init__(self, path):
        import os
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            raise UsageError(f"--hand-fifo {path}: cannot open ({exc.strerror}); start the emulator "
                             f"with --hand-fifo {path}") from None

    def act(self, action):
        import os
        os.write(self._fd, f"do {action}\n".encode())


class NoHand(Prompter):
    """Nobody at the bench: hand steps are skipped, confirmations are yes (``--hand skip --yes``)."""

    has_hand = False

    def hand(self, session, action):
        return False

    def confirm(self, text):
        return True
