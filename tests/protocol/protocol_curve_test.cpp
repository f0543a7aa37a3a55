// CURVE (PROTOCOL.md §12): key folders as `cosim keys` writes them, and a Hub and Links over
// tcp on loopback: the right keys talk, a key cosim does not accept is refused at the handshake
// (not after the peer timeout), a key cannot speak for another participant, and a Link without
// CURVE gets nothing through. Timeouts are short so the suite stays fast.
#include "coupler/curve_keys.hpp"
#include "coupler/transport.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <future>

namespace {

using namespace coupler;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& tag) {
  const fs::path d =
      fs::temp_directory_path() / ("scp_curve_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

TransportOptions fast() {
  TransportOptions o;
  o.heartbeat_interval = 0.1;
  o.peer_timeout = 5.0; // longer than any refusal may take: a refusal must not be a timeout
  return o;
}

unsigned mode_of(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
  return st.st_mode & 0777;
}

TEST(CurveKeys, AFolderHoldsAPairPerNameWithPrivateSecrets) {
  ASSERT_TRUE(curve_available()) << "Debian's libzmq is built with libsodium";
  const fs::path d = fresh_dir("folder");
  const auto written = make_key_folder(d, {"dem", "fluid"}, false);
  EXPECT_EQ(written.size(), 6u); // cosim, dem, fluid: .key and .pub each
  EXPECT_EQ(mode_of(d), 0700u);
  for (const char* n : {"cosim", "dem", "fluid"}) {
    EXPECT_EQ(mode_of(d / (std::string(n) + ".key")), 0600u) << n;
    const CurveKeyPair pair = read_key_file(d / (std::string(n) + ".key"));
    const CurveKeyPair pub = read_key_file(d / (std::string(n) + ".pub"));
    EXPECT_EQ(pair.public_key, pub.public_key);
    EXPECT_EQ(pair.secret_key.size(), 40u);
    EXPECT_TRUE(pub.secret_key.empty());
  }
  const CurveSettings hub = hub_curve_settings(d);
  EXPECT_EQ(hub.accepted.size(), 2u);
  const CurveSettings dem = link_curve_settings(d, "dem");
  EXPECT_EQ(dem.server_public, hub.own.public_key);
  EXPECT_EQ(hub.accepted.at(dem.own.public_key), "dem");
  // Keys are never replaced by accident: every host holding the old ones would be locked out.
  EXPECT_THROW(make_key_folder(d, {"dem"}, false), std::runtime_error);
  EXPECT_NO_THROW(make_key_folder(d, {"dem", "fluid"}, true));
  EXPECT_NE(link_curve_settings(d, "dem").own.public_key, dem.own.public_key);
  fs::remove_all(d);
}

TEST(CurveKeys, ABadFileIsRefusedNamingFileAndLine) {
  const fs::path d = fresh_dir("bad");
  make_key_folder(d, {"dem"}, false);
  const CurveKeyPair dem = read_key_file(d / "dem.key");
  const CurveKeyPair other = generate_curve_keys();
  auto expect_refusal = [&](const std::string& text, const std::string& says) {
    std::ofstream(d / "x.key") << text;
    try {
      read_key_file(d / "x.key");
      ADD_FAILURE() << "accepted:\n" << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  expect_refusal("# c\npublic-key = \"short\"\n", "x.key:2: public-key is not a CURVE key");
  expect_refusal("public = \"" + dem.public_key + "\"\n", "x.key:1: unknown key 'public'");
  expect_refusal("public-key " + dem.public_key + "\n", "x.key:1: expected public-key");
  expect_refusal("secret-key = \"" + dem.secret_key + "\"\n", "no public-key line");
  // A pair whose halves do not belong together (a hand-edited file).
  expect_refusal("public-key = \"" + other.public_key + "\"\nsecret-key = \"" + dem.secret_key +
                     "\"\n",
                 "is not the one of its secret-key");
  EXPECT_THROW(read_key_file(d / "missing.key"), std::runtime_error);
  fs::remove(d / "x.key");
  // Two participants with one key could impersonate each other.
  fs::copy_file(d / "dem.pub", d / "fluid.pub");
  EXPECT_THROW(hub_curve_settings(d), std::runtime_error);
  fs::remove_all(d);
}

struct CurveHub {
  fs::path keys = fresh_dir("hub");
  std::unique_ptr<Hub> hub;
  CurveHub() {
    make_key_folder(keys, {"dem", "fluid"}, false);
    TransportOptions o = fast();
    o.curve = hub_curve_settings(keys);
    hub = std::make_unique<Hub>("tcp://127.0.0.1:0", o);
  }
  ~CurveHub() { fs::remove_all(keys); }
};

TEST(Curve, TheRightKeysTalkOverTcp) {
  CurveHub h;
  auto peer = std::async(std::launch::async, [&] {
    TransportOptions o = fast();
    o.curve = link_curve_settings(h.keys, "dem");
    Link link(h.hub->endpoint(), "dem", "dem", o);
    Message w = link.handshake();
    Message m(MessageType::Bye, "dem");
    link.send(m);
    return w.get("run_id");
  });
  auto hello = h.hub->receive(3000ms);
  ASSERT_TRUE(hello);
  EXPECT_EQ(hello->peer, "dem");
  EXPECT_EQ(hello->message.type, MessageType::Hello);
  Message w(MessageType::Welcome, "cosim");
  w.set("run_id", std::string("curve"));
  h.hub->send("dem", w);
  auto bye = h.hub->receive(3000ms);
  ASSERT_TRUE(bye);
  EXPECT_EQ(bye->message.type, MessageType::Bye);
  EXPECT_EQ(peer.get(), "curve");
  EXPECT_TRUE(h.hub->take_refusals().empty());
}

TEST(Curve, AKeyCosimDoesNotAcceptIsRefusedAtTheHandshake) {
  CurveHub h;
  const fs::path stranger = fresh_dir("stranger");
  make_key_folder(stranger, {"dem"}, false);
  fs::copy_file(h.keys / "cosim.pub", stranger / "cosim.pub", fs::copy_options::overwrite_existing);
  TransportOptions o = fast();
  o.curve = link_curve_settings(stranger, "dem"); // the right cosim, a key it never saw
  const auto t0 = Clock::now();
  auto peer = std::async(std::launch::async, [&] {
    Link link(h.hub->endpoint(), "dem", "dem", o);
    try {
      link.handshake();
      return std::string("accepted");
    } catch (const PeerError& e) {
      return e.code() + ": " + e.what();
    } catch (const std::exception& e) {
      return std::string("other: ") + e.what();
    }
  });
  // The Hub hears nothing from it, and says why.
  EXPECT_FALSE(h.hub->receive(1000ms));
  const std::string said = peer.get();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(said.rfind("unauthorised: ", 0), 0u) << said;
  EXPECT_NE(said.find("refused the CURVE key of 'dem'"), std::string::npos) << said;
  EXPECT_LT(seconds, 4.0) << "a refusal must come before the 5 s peer timeout";
  const auto refusals = h.hub->take_refusals();
  ASSERT_FALSE(refusals.empty());
  EXPECT_NE(refusals[0].find("refused a connection from 127.0.0.1"), std::string::npos)
      << refusals[0];
  fs::remove_all(stranger);
}

TEST(Curve, AKeySpeaksOnlyForItsOwnParticipant) {
  CurveHub h;
  auto peer = std::async(std::launch::async, [&] {
    TransportOptions o = fast();
    o.curve = link_curve_settings(h.keys, "dem");
    Link link(h.hub->endpoint(), "fluid", "fluid", o); // dem's key, fluid's name
    try {
      link.handshake();
      return std::string("accepted");
    } catch (const PeerError& e) {
      return e.code();
    }
  });
  auto in = h.hub->receive(3000ms);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->message.type, MessageType::Error);
  EXPECT_EQ(in->message.get("code"), "unauthorised");
  EXPECT_EQ(in->peer[0], '#') << "the name was not bound";
  EXPECT_FALSE(h.hub->knows("fluid"));
  EXPECT_EQ(peer.get(), "unauthorised");
  const auto refusals = h.hub->take_refusals();
  ASSERT_EQ(refusals.size(), 1u);
  EXPECT_NE(refusals[0].find("key of 'dem' cannot say HELLO as 'fluid'"), std::string::npos)
      << refusals[0];
}

TEST(Curve, NoPlainTextGetsThrough) {
  CurveHub h;
  // A Link without CURVE, and one with a wrong cosim.pub: the Hub hears neither.
  const fs::path wrong = fresh_dir("wrong");
  make_key_folder(wrong, {"dem"}, false);
  fs::copy_file(h.keys / "dem.key", wrong / "dem.key", fs::copy_options::overwrite_existing);
  TransportOptions plain = fast(), misled = fast();
  plain.peer_timeout = misled.peer_timeout = 1.0;
  misled.curve = link_curve_settings(wrong, "dem"); // accepted key, another cosim's public key
  for (const TransportOptions* o : {&plain, &misled}) {
    auto peer = std::async(std::launch::async, [&] {
      Link link(h.hub->endpoint(), "dem", "dem", *o);
      try {
        link.handshake();
        return std::string("accepted");
      } catch (const std::exception& e) {
        return std::string(e.what());
      }
    });
    EXPECT_FALSE(h.hub->receive(1500ms));
    const std::string said = peer.get();
    EXPECT_NE(said, "accepted");
    if (o == &misled) {
      EXPECT_NE(said.find("CURVE"), std::string::npos) << said;
    }
    EXPECT_FALSE(h.hub->knows("dem"));
  }
  fs::remove_all(wrong);
}

} // namespace
