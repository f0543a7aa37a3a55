#include "coupler/participant.hpp"

#include <stdexcept>

namespace coupler {

namespace {

TransportOptions with_keys(TransportOptions options, const ParticipantArgs& args) {
  if (!args.keys.empty()) {
    options.curve = link_curve_settings(args.keys, args.name);
  }
  return options;
}

} // namespace

Participant::Participant(const ParticipantArgs& args, const std::string& role,
                         const std::map<std::string, std::string>& capabilities,
                         TransportOptions options)
    : name_(args.name), link_(args.endpoint, args.name, role, with_keys(options, args)) {
  if (role != "dem" && role != "fluid") {
    throw std::invalid_argument("participant role '" + role + "' (expected dem or fluid)");
  }
  welcome_ = link_.handshake(capabilities);
}

Participant::~Participant() = default;

bool Participant::answer_bye(const Message& m) {
  if (m.type != MessageType::Bye) {
    return false;
  }
  end_reason_ = m.has("reason") ? m.get("reason") : std::string("done");
  Message bye(MessageType::Bye, name_);
  bye.set("reason", std::string("done"));
  link_.send(bye);
  ongoing_ = false;
  return true;
}

void Participant::publish_mesh(const CouplingMesh& mesh) {
  link_.send(make_mesh_message(mesh, name_));
}

CouplingMesh Participant::receive_mesh() {
  while (true) {
    const Message m = link_.receive();
    if (answer_bye(m)) {
      throw std::runtime_error("cosim ended the run before the mesh agreement (BYE " +
                               (m.has("reason") ? m.get("reason") : std::string()) + ")");
    }
    if (m.type != MessageType::Mesh) {
      link_.send_error("unexpected", std::string(to_string(m.type)) + " where MESH was expected");
      continue;
    }
    CouplingMesh mesh = read_mesh_message(m); // a bad mesh: cosim checked it, so a bug: throw
    Message ready(MessageType::Ready, name_);
    ready.set("hash", mesh_hash_hex(mesh));
    link_.send(ready);
    return mesh;
  }
}

std::optional<PorosityWindow> Participant::receive_porosity(std::size_t n_triangles) {
  while (ongoing_) {
    Message m = link_.receive();
    if (answer_bye(m)) {
      break;
    }
    if (m.type != MessageType::Porosity) {
      link_.send_error("unexpected",
                       std::string(to_string(m.type)) + " where POROSITY or BYE was expected");
      continue;
    }
    window_ = m.window;
    time_ = m.time;
    try {
      PorosityWindow w;
      w.data = read_porosity_message(m, n_triangles);
      w.window = m.window;
      w.time = m.time;
      w.message = std::move(m);
      return w;
    } catch (const ProtocolError& e) {
      refuse(e.code(), e.what());
    }
  }
  return std::nullopt;
}

void Participant::send_pressure(const PressureData& d,
                                const std::map<std::string, double>& fields) {
  if (window_ < 0) {
    throw std::logic_error("send_pressure() before any POROSITY");
  }
  Message m = make_pressure_message(d, window_, time_, name_);
  for (const auto& [key, value] : fields) {
    m.set(key, value);
  }
  link_.send(m);
}

void Participant::refuse(const std::string& code, const std::string& text,
                         const std::map<std::string, std::int64_t>& fields) {
  Message err(MessageType::Error, name_);
  err.window = window_ >= 0 ? window_ : 0;
  err.time = time_;
  err.set("code", code);
  err.set("text", text);
  for (const auto& [key, value] : fields) {
    err.set(key, value);
  }
  link_.send(err);
}

void Participant::send_porosity(Message m) {
  if (pressure_at_ >= 0.0) {
    m.set("stats.pressure_at", pressure_at_);
  }
  m.set("stats.sent_at", clock_seconds()); // last: the hop to cosim starts here
  link_.send(m);
}

std::optional<Message> Participant::receive_pressure() {
  if (!ongoing_) {
    return std::nullopt;
  }
  Message m = link_.receive();
  if (answer_bye(m)) {
    return std::nullopt;
  }
  if (m.type != MessageType::Pressure) {
    link_.send_error("unexpected",
                     std::string("expected PRESSURE, got ") + std::string(to_string(m.type)));
    throw std::runtime_error("unexpected " + std::string(to_string(m.type)) +
                             " where PRESSURE was expected");
  }
  pressure_at_ = clock_seconds();
  return m;
}

void Participant::send_error(const std::string& code, const std::string& text) {
  link_.send_error(code, text);
}

void Participant::finalize() {
  while (ongoing_) {
    answer_bye(link_.receive()); // anything else after the last window is not an answer
  }
}

} // namespace coupler
