// Maven: com.microsoft.signalr:signalr:9.0.3 (it brings RxJava 3, Gson and OkHttp)
// Connects to the CAM hub, says Hello, subscribes to AgentState and prints every state.
import com.microsoft.signalr.HubConnection;
import com.microsoft.signalr.HubConnectionBuilder;
import java.util.List;
import java.util.Map;

public class CamDemo {
    static final int PROTOCOL_VERSION = 1;

    // Field names are the JSON names (Gson maps them as they are). Unset optional fields stay null and are not sent.
    public static class AgentState {
        public String id;
        public long seq;
        public double t;
        public double[] position; // [east, north, up] metres
        public double[] velocity; // metres per second
        public double[] attitude; // [roll, pitch, yaw] radians
        public String mode;
        public Long epoch;
    }

    public static class Hello {
        public int protocolVersion = PROTOCOL_VERSION;
        public String ownerId = "java-demo";
        public String ownerKind = "external";
        public String name = "Java demo";
    }

    public static class Subscription {
        public List<String> topics = List.of("AgentState");
    }

    public static class World {
        public String name;
        public Map<String, Double> origin;
    }

    public static class Welcome {
        public int protocolVersion;
        public String connectionId;
        public World world;
        public long hubTime;
    }

    public static class WorldSnapshot {
        public List<Map<String, Object>> agents;
    }

    public static void main(String[] args) throws Exception {
        String url = args.length > 0 ? args[0] : "http://localhost:8080/hub";
        HubConnection hub = HubConnectionBuilder.create(url).build();
        hub.on("AgentState", (AgentState s) -> System.out.printf("%s seq=%d at [%.1f, %.1f, %.1f] m, %s%n",
                s.id, s.seq, s.position[0], s.position[1], s.position[2], s.mode), AgentState.class);
        hub.start().blockingAwait();
        Welcome welcome = hub.invoke(Welcome.class, "Hello", new Hello()).blockingGet();
        System.out.println("connected to world " + welcome.world.name);
        WorldSnapshot snapshot = hub.invoke(WorldSnapshot.class, "Subscribe", new Subscription()).blockingGet();
        System.out.println(snapshot.agents.size() + " agents in the world now");
        Thread.currentThread().join(); // keep printing until killed
    }
}
