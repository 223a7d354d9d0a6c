"""The UDP hub between the simulated robots and a GameController: real sockets on loopback."""
import errno
import socket

import pytest

from runtime.gamecontroller import packets as P
from runtime.ports import Network
from sim.network import PortInUse, UdpHub


@pytest.fixture
def hub():
    with UdpHub(gc_port=0) as h:
        yield h


@pytest.fixture
def sender():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    yield s
    s.close()


def _send(sock, hub, *datagrams, port=None):
    for d in datagrams:
        sock.sendto(d, ("127.0.0.1", port or hub.gc_port))
    hub.expect(len(datagrams))
    hub.poll()


def test_gc_port_zero_binds_a_real_port(hub):
    assert hub.gc_port > 0 and hub.gc_port in hub.ports and hub.send_port != hub.gc_port
    assert hub.return_port is None


def test_every_robot_gets_a_copy_in_order_with_the_sender(hub, sender):
    nets = [hub.port(rid) for rid in ("blue1", "blue2", "red1")]
    assert all(isinstance(n, Network) for n in nets)
    _send(sender, hub, b"one", b"two", b"three")
    for net in nets:
        got = net.receive(hub.gc_port)
        assert [d for d, _ in got] == [b"one", b"two", b"three"]
        assert all(addr == sender.getsockname() for _, addr in got)
        assert net.receive(hub.gc_port) == []        # taken
    assert hub.stats()["delivered"] == 9 and hub.stats()["received"] == 3


def test_a_robot_registered_later_sees_only_later_datagrams(hub, sender):
    early = hub.port("blue1")
    _send(sender, hub, b"a")
    late = hub.port("blue2")
    _send(sender, hub, b"b")
    assert [d for d, _ in early.receive(hub.gc_port)] == [b"a", b"b"]
    assert [d for d, _ in late.receive(hub.gc_port)] == [b"b"]


def test_a_full_inbox_drops_the_oldest_and_counts():
    with UdpHub(gc_port=0, inbox_size=4) as hub, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        reader, idle = hub.port("blue1"), hub.port("blue2")
        _send(s, hub, *[bytes([i]) for i in range(10)])
        assert [d for d, _ in reader.receive(hub.gc_port)] == [bytes([i]) for i in range(6, 10)]
        assert hub.stats()["dropped"] == {"blue1": 6, "blue2": 6}
        _send(s, hub, b"x")
        assert [d for d, _ in idle.receive(hub.gc_port)] == [bytes([i]) for i in range(7, 10)] + [b"x"]
        assert hub.stats()["dropped"] == {"blue1": 6, "blue2": 7}


def test_return_packets_on_the_gc_port_go_to_the_callbacks_not_the_robots(hub, sender):
    net = hub.port("blue1")
    heard = []
    hub.on_return.append(lambda data, addr: heard.append((data, addr)))
    ret = P.build_return(P.ReturnData(1, team=25, player=2, message=P.RETURN_ALIVE))
    _send(sender, hub, ret, b"RGme not really")
    assert heard == [(ret, sender.getsockname())]
    assert [d for d, _ in net.receive(hub.gc_port)] == [b"RGme not really"]
    assert hub.stats()["returns"] == 1


def test_a_robot_answering_on_the_gc_port_reaches_the_callbacks_in_the_next_poll(hub):
    """v7: robots send their return packets to the GameController's port 3838, which the hub owns."""
    net = hub.port("blue1")
    heard = []
    hub.on_return.append(lambda data, addr: heard.append(data))
    ret = P.build_return(P.ReturnData(1, team=25, player=1))
    net.send(ret, ("127.0.0.1", hub.gc_port))
    assert heard == []
    hub.poll()
    assert heard == [ret] and net.receive(hub.gc_port) == []
    assert hub.stats()["late"] == 0


def test_the_return_port_hands_everything_to_the_callbacks(sender):
    with UdpHub(gc_port=0, return_port=0) as hub:
        net = hub.port("blue1")
        heard = []
        hub.on_return.append(lambda data, addr: heard.append(data))
        ret = P.build_return(P.ReturnData(4, team=25, player=1))
        _send(sender, hub, ret, b"garbage", port=hub.return_port)
        assert heard == [ret]
        assert hub.stats()["ignored_on_return_port"] == 1
        with pytest.raises(ValueError, match=f"no UDP port {hub.return_port}"):
            net.receive(hub.return_port)


def test_a_failing_callback_is_counted_and_the_others_still_run(hub, sender):
    heard = []
    hub.on_return.extend([lambda d, a: 1 / 0, lambda d, a: heard.append(d)])
    _send(sender, hub, b"RGrt....")
    assert heard == [b"RGrt...."] and hub.stats()["callback_errors"] == 1
    assert "ZeroDivisionError" in hub.stats()["last_error"]


def test_what_the_hub_sends_to_itself_is_seen_in_the_same_poll(hub):
    """The built-in GameController sends in tick k; the robots read it in tick k (no expect() needed)."""
    net = hub.port("blue1")
    for k in range(200):
        hub.send(b"tick%d" % k, ("127.0.0.1", hub.gc_port))
        hub.poll()
        assert [d for d, _ in net.receive(hub.gc_port)] == [b"tick%d" % k]
    assert hub.stats()["late"] == 0 and hub.stats()["sent"] == 200


def test_an_expected_datagram_that_never_comes_is_counted_late(hub):
    hub.port("blue1")
    hub.expect(2)
    hub.poll()            # waits at most expect_timeout_s, then gives up
    assert hub.stats()["late"] == 2
    hub.poll()            # and does not wait again
    assert hub.stats()["late"] == 2


def test_send_errors_are_counted_not_raised(hub):
    net = hub.port("blue1")
    net.send(b"x", ("256.1.1.1", 3838))
    net.send(b"x", ("127.0.0.1", 70000))
    net.send(b"x" * 70000, ("127.0.0.1", hub.gc_port))
    assert hub.stats()["send_errors"] == 3 and hub.stats()["sent"] == 0
    assert hub.last_error.startswith(f"send to ('127.0.0.1', {hub.gc_port}): ")  # the last one: too long


def test_a_port_in_use_is_one_clear_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        with pytest.raises(PortInUse) as info:
            UdpHub(gc_port=port)
        assert info.value.errno == errno.EADDRINUSE and info.value.port == port
        assert str(info.value) == (f"UDP port {port} is in use (another Touchline or GameController?): "
                                   f"use --gc-port or --gamecontroller none")
    with UdpHub(gc_port=0) as first:
        with pytest.raises(PortInUse, match="use --gc-port"):
            UdpHub(gc_port=first.gc_port)
        with pytest.raises(PortInUse, match="return packets"):
            UdpHub(gc_port=0, return_port=first.gc_port)


def test_close_releases_the_ports():
    hub = UdpHub(gc_port=0, return_port=0)
    ports = (hub.gc_port, hub.return_port)
    net = hub.port("blue1")
    hub.close()
    hub.close()  # twice is fine
    assert hub.poll() == 0 and net.receive(ports[0]) == []
    net.send(b"x", ("127.0.0.1", ports[0]))
    assert hub.stats()["send_errors"] == 1
    with UdpHub(gc_port=ports[0], return_port=ports[1]) as again:
        assert (again.gc_port, again.return_port) == ports


def test_receiving_on_a_port_the_hub_does_not_have_names_the_ports(hub):
    net = hub.port("blue1")
    with pytest.raises(ValueError, match=f"no UDP port 1 on this hub for blue1.*GameController port is {hub.gc_port}"):
        net.receive(1)


def test_listen_opens_another_robot_port(hub, sender):
    net = hub.port("blue1")
    team_port = hub.listen(0)
    _send(sender, hub, b"team message", port=team_port)
    assert [d for d, _ in net.receive(team_port)] == [b"team message"]
    assert net.receive(hub.gc_port) == []


def test_bound_to_all_interfaces_it_hears_loopback_and_broadcasts_come_back():
    with UdpHub(bind_host="0.0.0.0", gc_port=0) as hub:
        net = hub.port("blue1")
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            _send(s, hub, b"over loopback")
        assert [d for d, _ in net.receive(hub.gc_port)] == [b"over loopback"]
        hub.send(b"broadcast", ("255.255.255.255", hub.gc_port))
        hub.poll()
        got = [d for d, _ in net.receive(hub.gc_port)]
        # a machine without a broadcast route refuses the send: counted, never raised
        assert got == [b"broadcast"] or hub.stats()["send_errors"] == 1


def test_a_packet_sent_in_a_world_tick_reaches_the_robot_in_that_tick():
    """The lockstep chain: a GameController stand-in sends through the hub, the hub polls, the robot's
    receiver reads, all in one World.step; gcm.game shows the packet of the very tick it was sent."""
    import uuid

    from runtime.gamecontroller.receiver import GameControl
    from runtime.shm import Blackboard
    from sim.world import World

    with World("single") as world, UdpHub(gc_port=0) as hub, Blackboard("blue1", f"net{uuid.uuid4().hex[:8]}") as bb:
        robot = world.robots[world.robot_ids[0]]
        rx = GameControl(robot.robot_id, robot, bb, hub.port(robot.robot_id), 25, P.TEAM_BLUE, 1, port=hub.gc_port)
        sent_at = {}

        def gamecontroller():
            k = world.tick
            if k % 10 == 0:   # every 10 ticks the next state: initial, ready, set, playing, finished
                d = P.GameControlData.default(18, (25, 26), state=min(k // 10, P.STATE_FINISHED))
                hub.send(P.build_control(d), ("127.0.0.1", hub.gc_port))
                sent_at[d.state] = robot.time_s()
            hub.poll()

        world.controllers["gamecontroller"] = gamecontroller   # runs before the robot's controller
        world.controllers[robot.robot_id] = rx.update
        seen = []
        for _ in range(50):
            world.step(1)
            g = bb["gcm.game"].read()
            seen.append((int(g["state"]), float(g["last_update"])))
        assert [s for s, _ in seen[::10]] == [0, 1, 2, 3, 4]
        assert all(t == sent_at[s] for s, t in seen[::10])      # applied in the tick it was sent
        assert hub.stats()["late"] == 0 and rx.counts["accepted"] == 5 and not world.faults
