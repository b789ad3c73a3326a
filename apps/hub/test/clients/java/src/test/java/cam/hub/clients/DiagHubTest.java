package cam.hub.clients;

import static org.junit.jupiter.api.Assertions.assertEquals;
import static org.junit.jupiter.api.Assertions.assertInstanceOf;
import static org.junit.jupiter.api.Assertions.assertNotNull;
import static org.junit.jupiter.api.Assertions.assertThrows;
import static org.junit.jupiter.api.Assertions.assertTrue;

import com.microsoft.signalr.HubConnection;
import com.microsoft.signalr.HubConnectionBuilder;
import com.microsoft.signalr.HubConnectionState;
import com.microsoft.signalr.HubException;
import com.microsoft.signalr.TransportEnum;
import io.reactivex.rxjava3.core.Single;
import io.reactivex.rxjava3.subjects.ReplaySubject;
import java.util.ArrayList;
import java.util.List;
import java.util.concurrent.CompletableFuture;
import java.util.concurrent.CopyOnWriteArrayList;
import java.util.concurrent.TimeUnit;
import org.junit.jupiter.api.AfterEach;
import org.junit.jupiter.api.Test;
import org.junit.jupiter.api.Timeout;

/**
 * Drives the hub's /diag hub with Microsoft's Java SignalR client over real sockets.
 * The hub's base URL (for example http://127.0.0.1:5000) comes from CAM_HUB_URL.
 */
@Timeout(value = 30, unit = TimeUnit.SECONDS)
class DiagHubTest {
    private static final long WAIT_S = 10;
    private final List<HubConnection> opened = new ArrayList<>();

    private static String hubUrl() {
        String base = System.getenv("CAM_HUB_URL");
        assertNotNull(base, "CAM_HUB_URL must name the hub's base URL (scripts/test-java.sh sets it)");
        return base.replaceAll("/+$", "") + "/diag";
    }

    private HubConnection connect(TransportEnum transport) {
        HubConnection c = HubConnectionBuilder.create(hubUrl()).withTransport(transport).build();
        opened.add(c);
        assertTrue(c.start().blockingAwait(WAIT_S, TimeUnit.SECONDS), "start() did not complete");
        assertEquals(HubConnectionState.CONNECTED, c.getConnectionState());
        return c;
    }

    private HubConnection connect() {
        return connect(TransportEnum.WEBSOCKETS);
    }

    @AfterEach
    void stopAll() {
        // stop() sends Close and waits for the server's close frame: a hang here is a server bug.
        for (HubConnection c : opened) {
            assertTrue(c.stop().blockingAwait(WAIT_S, TimeUnit.SECONDS), "stop() did not complete");
        }
        opened.clear();
    }

    @Test
    void echoReturnsTheArgument() {
        HubConnection c = connect();
        assertEquals("hello from java", c.invoke(String.class, "Echo", "hello from java").timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
        assertEquals(42.5, c.invoke(Double.class, "Echo", 42.5).timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
    }

    @Test
    void echoOfAnObject() {
        HubConnection c = connect();
        Point p = new Point();
        p.x = 1.25;
        p.label = "pad-7";
        Point back = c.invoke(Point.class, "Echo", p).timeout(WAIT_S, TimeUnit.SECONDS).blockingGet();
        assertEquals(1.25, back.x);
        assertEquals("pad-7", back.label);
    }

    @Test
    void connectionIdMatchesTheClientsView() {
        HubConnection c = connect();
        String id = c.invoke(String.class, "ConnectionId").timeout(WAIT_S, TimeUnit.SECONDS).blockingGet();
        assertEquals(c.getConnectionId(), id);
    }

    @Test
    void throwSurfacesTheServerMessage() {
        HubConnection c = connect();
        RuntimeException e = assertThrows(RuntimeException.class,
            () -> c.invoke(String.class, "Throw", "runway closed").timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
        Throwable cause = e instanceof HubException ? e : e.getCause();
        assertInstanceOf(HubException.class, cause);
        assertTrue(cause.getMessage().contains("runway closed"), cause.getMessage());
    }

    @Test
    void counterStreamsInOrder() {
        HubConnection c = connect();
        List<Integer> items = c.stream(Integer.class, "Counter", 5, 10)
            .timeout(WAIT_S, TimeUnit.SECONDS)
            .toList()
            .blockingGet();
        assertEquals(List.of(0, 1, 2, 3, 4), items);
    }

    @Test
    void counterStreamStopsWhenTaken() {
        HubConnection c = connect();
        // take(3) disposes the subscription, which sends CancelInvocation; the connection goes on
        List<Integer> items = c.stream(Integer.class, "Counter", 1000, 5)
            .take(3)
            .timeout(WAIT_S, TimeUnit.SECONDS)
            .toList()
            .blockingGet();
        assertEquals(List.of(0, 1, 2), items);
        assertEquals("after", c.invoke(String.class, "Echo", "after").timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
    }

    @Test
    void sumOfAClientToServerStream() {
        HubConnection c = connect();
        ReplaySubject<Double> up = ReplaySubject.create();
        Single<Double> sum = c.invoke(Double.class, "Sum", up);
        up.onNext(1.5);
        up.onNext(2.0);
        up.onNext(10.0);
        up.onComplete();
        assertEquals(13.5, sum.timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
    }

    @Test
    void broadcastReachesBothConnections() throws Exception {
        HubConnection a = connect();
        HubConnection b = connect();
        CompletableFuture<String> atA = new CompletableFuture<>();
        CompletableFuture<String> atB = new CompletableFuture<>();
        a.on("Broadcast", atA::complete, String.class);
        b.on("Broadcast", atB::complete, String.class);
        assertTrue(a.invoke("Broadcast", "to everyone").blockingAwait(WAIT_S, TimeUnit.SECONDS));
        assertEquals("to everyone", atA.get(WAIT_S, TimeUnit.SECONDS));
        assertEquals("to everyone", atB.get(WAIT_S, TimeUnit.SECONDS));
    }

    @Test
    void groupMessageReachesMembersOnly() throws Exception {
        HubConnection member = connect();
        HubConnection outsider = connect();
        CompletableFuture<String> atMember = new CompletableFuture<>();
        List<String> atOutsider = new CopyOnWriteArrayList<>();
        member.on("GroupMessage", (g, x) -> atMember.complete(g + ":" + x), String.class, String.class);
        outsider.on("GroupMessage", (g, x) -> atOutsider.add(g + ":" + x), String.class, String.class);
        CompletableFuture<String> marker = new CompletableFuture<>();
        outsider.on("Broadcast", marker::complete, String.class);

        assertTrue(member.invoke("JoinGroup", "tower").blockingAwait(WAIT_S, TimeUnit.SECONDS));
        assertTrue(outsider.invoke("SendToGroup", "tower", "cleared").blockingAwait(WAIT_S, TimeUnit.SECONDS));
        assertEquals("tower:cleared", atMember.get(WAIT_S, TimeUnit.SECONDS));
        // a later broadcast reaches the outsider; had it been in the group, the group message came first
        assertTrue(outsider.invoke("Broadcast", "marker").blockingAwait(WAIT_S, TimeUnit.SECONDS));
        assertEquals("marker", marker.get(WAIT_S, TimeUnit.SECONDS));
        assertEquals(List.of(), atOutsider);
    }

    @Test
    void askClientReturnsTheClientResult() {
        HubConnection c = connect();
        c.onWithResult("Ask", (String q) -> Single.just("java answers " + q), String.class);
        assertEquals("java answers why", c.invoke(String.class, "AskClient", "why").timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
    }

    @Test
    void echoOverLongPolling() {
        HubConnection c = connect(TransportEnum.LONG_POLLING);
        assertEquals("polled", c.invoke(String.class, "Echo", "polled").timeout(WAIT_S, TimeUnit.SECONDS).blockingGet());
    }

    /** A plain object for Gson to map both ways. */
    static final class Point {
        double x;
        String label;
    }
}
