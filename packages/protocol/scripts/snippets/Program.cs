// dotnet add package Microsoft.AspNetCore.SignalR.Client
// Connects to the CAM hub, says Hello, subscribes to AgentState and prints every state.
using System.Text.Json;
using Microsoft.AspNetCore.SignalR.Client;

const int ProtocolVersion = 1;
var url = args.Length > 0 ? args[0] : "http://localhost:8080/hub";

var connection = new HubConnectionBuilder().WithUrl(url).Build();

connection.On<AgentState>("AgentState", s =>
    Console.WriteLine($"{s.Id} seq={s.Seq} at [{string.Join(", ", s.Position)}] m, {s.Mode}"));

await connection.StartAsync();
var welcome = await connection.InvokeAsync<Welcome>("Hello", new Hello(ProtocolVersion, "csharp-demo", "external", "C# demo"));
Console.WriteLine($"connected to world {welcome.World.Name}");
var snapshot = await connection.InvokeAsync<JsonElement>("Subscribe", new Subscription(new[] { "AgentState" }));
Console.WriteLine($"{snapshot.GetProperty("agents").GetArrayLength()} agents in the world now");
await Task.Delay(Timeout.Infinite);

// Property names become camelCase on the wire (the SignalR JSON protocol's default), matching the schemas;
// unset optional fields go out as null, which the hub reads as absent.
record Hello(int ProtocolVersion, string OwnerId, string OwnerKind, string? Name = null, int? Capacity = null);
record Subscription(string[] Topics, string[]? AgentIds = null, bool? Batched = null);
record GeoPoint(double Lat, double Lon, double? Alt);
record World(string Name, GeoPoint Origin);
record Welcome(int ProtocolVersion, string ConnectionId, World World, long HubTime);
record AgentState(string Id, long Seq, double T, double[] Position, double[] Velocity, double[] Attitude, string Mode, long? Epoch);
