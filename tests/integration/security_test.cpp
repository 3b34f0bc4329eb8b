// DDS Security between robot and workstation (deploy/security/make-security.sh, TransportOptions
// .security_dir): the script's certificates and signed documents, the start-up checks, and a
// multi-process run in which the secured robot and workstation exchange frames, poses and plans
// while participants without valid credentials, with forged permissions or with the robot's
// credentials get nothing through.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "terrain/testing/files.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/security.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;
namespace topics = transport::topics;
using namespace std::chrono_literals;
using testing::ChildProcess;

std::string PeerPath() { return testing::BinDir() + "/../tests/terrain-security-peer"; }
std::string ScriptPath() { return testing::SourceDir() + "/deploy/security/make-security.sh"; }

// RunCommand does not search PATH.
std::string Openssl() {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path != nullptr ? path : "/usr/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && fs::exists(fs::path(dir) / "openssl")) return (fs::path(dir) / "openssl").string();
  }
  return "/usr/bin/openssl";
}

int RunTool(const std::vector<std::string>& argv, std::string* out = nullptr) {
  std::string o, e;
  const int code = testing::RunCommand(argv, &o, &e, 60s);
  if (out != nullptr) *out = o + e;
  return code;
}

// The security material every test uses, made once: the project's (robot, workstation), a
// foreign CA's (same host names, another CA), and "forged": the robot's real identity with
// permissions granting the workstation's topics, signed by the foreign CA.
struct Material {
  fs::path root;
  fs::path project;
  fs::path foreign;
  fs::path forged;
  std::string error;  // empty when everything was made
};

const Material& GetMaterial() {
  static const Material material = [] {
    Material m;
    m.root = fs::path(::testing::TempDir()) / "security";
    m.project = m.root / "project";
    m.foreign = m.root / "foreign";
    m.forged = m.root / "forged";
    fs::remove_all(m.root);
    fs::create_directories(m.root);
    std::string out;
    for (const fs::path& dir : {m.project, m.foreign}) {
      if (RunTool({ScriptPath(), dir.string()}, &out) != 0) {
        m.error = "make-security.sh " + dir.string() + " failed: " + out;
        return m;
      }
    }
    fs::create_directories(m.forged);
    for (const char* file : {"identity_ca.pem", "cert.pem", "key.pem"}) {
      fs::copy_file(m.project / "robot" / file, m.forged / file);
    }
    fs::copy_file(m.foreign / "ca" / "ca.pem", m.forged / "permissions_ca.pem");
    fs::copy_file(m.foreign / "robot" / "governance.p7s", m.forged / "governance.p7s");
    std::string permissions = testing::ReadTextFile(m.foreign / "workstation" / "permissions.xml");
    permissions = std::regex_replace(permissions, std::regex("<subject_name>[^<]*</subject_name>"),
                                     "<subject_name>CN=robot,O=terrain,C=PL</subject_name>");
    testing::WriteTextFile(m.forged / "permissions.xml", permissions);
    if (RunTool({Openssl(), "smime", "-sign", "-text", "-in", (m.forged / "permissions.xml").string(),
             "-out", (m.forged / "permissions.p7s").string(), "-signer",
             (m.foreign / "ca" / "ca.pem").string(), "-inkey", (m.foreign / "ca" / "ca.key").string()},
            &out) != 0) {
      m.error = "signing the forged permissions failed: " + out;
    }
    return m;
  }();
  return material;
}

#define REQUIRE_MATERIAL() ASSERT_TRUE(GetMaterial().error.empty()) << GetMaterial().error

// Topics between <TAG> and </TAG> of a permissions document.
std::set<std::string> TopicsIn(const std::string& xml, const std::string& tag) {
  std::set<std::string> result;
  const size_t begin = xml.find("<" + tag + ">");
  const size_t end = xml.find("</" + tag + ">");
  if (begin == std::string::npos || end == std::string::npos) return result;
  const std::string section = xml.substr(begin, end - begin);
  const std::regex topic("<topic>([^<]*)</topic>");
  for (auto it = std::sregex_iterator(section.begin(), section.end(), topic); it != std::sregex_iterator(); ++it) {
    result.insert((*it)[1]);
  }
  return result;
}

TEST(MakeSecurity, IsIdempotentAndSignsWhatTheTableSays) {
  REQUIRE_MATERIAL();
  const fs::path dir = GetMaterial().project;
  const std::string ca = testing::ReadTextFile(dir / "ca" / "ca.pem");
  const std::string robot_cert = testing::ReadTextFile(dir / "robot" / "cert.pem");
  const std::string ws_key = testing::ReadTextFile(dir / "workstation" / "key.pem");
  std::string out;
  ASSERT_EQ(RunTool({ScriptPath(), dir.string()}, &out), 0) << out;
  EXPECT_NE(out.find("keeping the project CA"), std::string::npos) << out;
  EXPECT_NE(out.find("keeping the robot certificate"), std::string::npos) << out;
  EXPECT_EQ(testing::ReadTextFile(dir / "ca" / "ca.pem"), ca) << "a second run replaced the CA";
  EXPECT_EQ(testing::ReadTextFile(dir / "robot" / "cert.pem"), robot_cert);
  EXPECT_EQ(testing::ReadTextFile(dir / "workstation" / "key.pem"), ws_key);

  for (const std::string host : {"robot", "workstation"}) {
    const fs::path h = dir / host;
    EXPECT_EQ(RunTool({Openssl(), "verify", "-CAfile", (h / "identity_ca.pem").string(), (h / "cert.pem").string()}, &out), 0) << out;
    // The signed documents verify against the CA and carry exactly the unsigned text.
    const fs::path extracted = GetMaterial().root / (host + "_permissions.out");
    ASSERT_EQ(RunTool({Openssl(), "smime", "-verify", "-text", "-in", (h / "permissions.p7s").string(), "-CAfile",
                   (h / "permissions_ca.pem").string(), "-out", extracted.string()}, &out), 0) << out;
    // (S/MIME text mode signs the canonical CRLF form.)
    EXPECT_EQ(std::regex_replace(testing::ReadTextFile(extracted), std::regex("\r"), ""), testing::ReadTextFile(h / "permissions.xml"));
    ASSERT_EQ(RunTool({Openssl(), "smime", "-verify", "-text", "-in", (h / "governance.p7s").string(), "-CAfile",
                   (h / "permissions_ca.pem").string(), "-out", extracted.string()}, &out), 0) << out;
    const std::string governance = testing::ReadTextFile(extracted);
    // Whole-message protection is off by default (Fast DDS 2.9.1 aborts with it, see the script
    // and WriterSurvivesReadersLeaving); discovery, liveliness, submessages and data are encrypted.
    const char* rtps = std::getenv("TERRAIN_SECURITY_RTPS_PROTECTION");
    EXPECT_NE(governance.find(std::string("<rtps_protection_kind>") + (rtps != nullptr ? rtps : "NONE") +
                              "</rtps_protection_kind>"), std::string::npos);
    EXPECT_NE(governance.find("<discovery_protection_kind>ENCRYPT</discovery_protection_kind>"), std::string::npos);
    EXPECT_NE(governance.find("<liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>"), std::string::npos);
    EXPECT_NE(governance.find("<metadata_protection_kind>ENCRYPT</metadata_protection_kind>"), std::string::npos);
    EXPECT_NE(governance.find("<data_protection_kind>ENCRYPT</data_protection_kind>"), std::string::npos);
    EXPECT_NE(governance.find("<allow_unauthenticated_participants>false</allow_unauthenticated_participants>"), std::string::npos);
    EXPECT_NE(governance.find("<enable_write_access_control>true</enable_write_access_control>"), std::string::npos);
    EXPECT_NE(governance.find("<enable_read_access_control>true</enable_read_access_control>"), std::string::npos);
    // The grant names the certificate's subject.
    EXPECT_NE(testing::ReadTextFile(h / "permissions.xml").find("<subject_name>CN=" + host + ",O=terrain,C=PL</subject_name>"),
              std::string::npos);
  }

  const std::string robot = testing::ReadTextFile(dir / "robot" / "permissions.xml");
  const std::string ws = testing::ReadTextFile(dir / "workstation" / "permissions.xml");
  const std::set<std::string> robot_pub = TopicsIn(robot, "publish");
  const std::set<std::string> ws_pub = TopicsIn(ws, "publish");
  EXPECT_EQ(robot_pub, (std::set<std::string>{topics::kFrames.name, topics::kCameraPose.name,
                                              topics::kBlockFeatures.name, topics::kVoxelColumns.name,
                                              topics::kHeartbeat.name}));
  EXPECT_EQ(ws_pub, (std::set<std::string>{topics::kBlockLabels.name, topics::kGridTiles.name,
                                           topics::kGridQueryRequest.name, topics::kGridQueryReply.name,
                                           topics::kPlanRequest.name, topics::kPlanCancel.name,
                                           topics::kPlanResult.name, topics::kPlanProgress.name,
                                           topics::kHeartbeat.name}));
  // Every topic of the system has a publisher, and a host subscribes to what it publishes.
  for (const auto& topic : transport::AllTopics()) {
    EXPECT_TRUE(robot_pub.count(topic.name) + ws_pub.count(topic.name) > 0) << topic.name << " has no publisher";
  }
  const std::set<std::string> robot_sub = TopicsIn(robot, "subscribe");
  const std::set<std::string> ws_sub = TopicsIn(ws, "subscribe");
  for (const auto& t : robot_pub) EXPECT_TRUE(robot_sub.count(t)) << t;
  for (const auto& t : ws_pub) EXPECT_TRUE(ws_sub.count(t)) << t;
  // What crosses the link: the workstation reads the robot's outputs, the robot reads plans.
  for (const auto& t : robot_pub) EXPECT_TRUE(ws_sub.count(t)) << t;
  EXPECT_TRUE(robot_sub.count(topics::kPlanResult.name));
  EXPECT_FALSE(robot_sub.count(topics::kPlanRequest.name));
}

TEST(SecurityDir, MissingOrWrongFilesAreNamed) {
  REQUIRE_MATERIAL();
  const fs::path broken = GetMaterial().root / "broken";
  auto fresh = [&] {
    fs::remove_all(broken);
    fs::copy(GetMaterial().project / "robot", broken);
  };
  auto error_of = [&](const std::string& dir) -> std::string {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    options.set_security_dir(dir);
    try {
      transport::Participant participant(options);
    } catch (const transport::TransportError& e) {
      return e.what();
    }
    return "no error";
  };

  fresh();
  EXPECT_EQ(transport::CheckSecurityDir(broken.string()).certificate, (broken / "cert.pem").string());
  fs::remove(broken / "cert.pem");
  EXPECT_EQ(error_of(broken.string()),
            "DDS security file '" + (broken / "cert.pem").string() + "' (identity certificate) does not exist");

  fresh();
  testing::WriteTextFile(broken / "key.pem", "not a key\n");
  EXPECT_EQ(error_of(broken.string()),
            "DDS security file '" + (broken / "key.pem").string() + "' (private key) is not a PEM private key");

  fresh();
  testing::WriteTextFile(broken / "governance.p7s", "");
  EXPECT_EQ(error_of(broken.string()),
            "DDS security file '" + (broken / "governance.p7s").string() + "' (signed governance) is empty");

  fresh();
  fs::copy_file(broken / "permissions.xml", broken / "permissions.p7s", fs::copy_options::overwrite_existing);
  EXPECT_NE(error_of(broken.string()).find("permissions.p7s' (signed permissions) is not an S/MIME-signed document"),
            std::string::npos);

  fresh();
  fs::remove(broken / "identity_ca.pem");
  fs::create_directory(broken / "identity_ca.pem");
  EXPECT_EQ(error_of(broken.string()),
            "DDS security file '" + (broken / "identity_ca.pem").string() + "' (identity CA) is not a regular file");

  const std::string missing = (GetMaterial().root / "no_such_dir").string();
  EXPECT_EQ(error_of(missing), "DDS security directory '" + missing +
                                   "' does not exist (make it with deploy/security/make-security.sh)");

  // TERRAIN_DDS_SECURITY sets the directory.
  ::setenv("TERRAIN_DDS_SECURITY", missing.c_str(), 1);
  const transport::TransportOptions options = transport::WithEnvironmentOverrides({});
  ::unsetenv("TERRAIN_DDS_SECURITY");
  EXPECT_EQ(options.security_dir(), missing);
  EXPECT_EQ(transport::WithEnvironmentOverrides({}).security_dir(), "");
}

TEST(SecurityDir, PermissionsOfAnotherHostAreRejectedAtStart) {
  REQUIRE_MATERIAL();
  // The robot's identity with the workstation's (validly signed) permissions: the grant's subject
  // is not the certificate's, so Fast DDS refuses to create the participant.
  const fs::path mixed = GetMaterial().root / "mixed";
  fs::remove_all(mixed);
  fs::copy(GetMaterial().project / "robot", mixed);
  fs::copy_file(GetMaterial().project / "workstation" / "permissions.p7s", mixed / "permissions.p7s",
                fs::copy_options::overwrite_existing);
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  options.set_security_dir(mixed.string());
  try {
    transport::Participant participant(options);
    FAIL() << "a participant was created with another host's permissions";
  } catch (const transport::TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create the secured DDS participant on domain " +
                                         std::to_string(testing::TestDomain()) + " with the security files in '" +
                                         mixed.string() + "'"),
              std::string::npos)
        << e.what();
  }
  // The same directory with its own permissions works (the failure above is the mismatch).
  fs::copy_file(GetMaterial().project / "robot" / "permissions.p7s", mixed / "permissions.p7s",
                fs::copy_options::overwrite_existing);
  options.set_security_dir(mixed.string());
  EXPECT_NO_THROW(transport::Participant participant(options));
}

TEST(SecurityDir, ServicesTakeTheSecurityFlag) {
  REQUIRE_MATERIAL();
  const std::string bridge = testing::BinDir() + "/terrain-pose-bridge";
  const std::string dir = (GetMaterial().project / "robot").string();
  std::string out;
  ASSERT_EQ(RunTool({bridge, "--print-config", "--security", dir}, &out), 0) << out;
  EXPECT_NE(out.find("security_dir: \"" + dir + "\""), std::string::npos) << out;

  const fs::path broken = GetMaterial().root / "broken_flag";
  fs::remove_all(broken);
  fs::copy(dir, broken);
  fs::remove(broken / "key.pem");
  EXPECT_EQ(RunTool({bridge, "--stdin", "--domain", std::to_string(testing::TestDomain()), "--security",
                 broken.string()}, &out), 1) << out;
  EXPECT_NE(out.find("DDS security file '" + (broken / "key.pem").string() + "' (private key) does not exist"),
            std::string::npos) << out;
}

// "RECV <topic> <tag>" lines of a peer: the tags it received on `topic` (every topic if empty).
std::set<std::string> Received(const std::string& output, const std::string& topic = "") {
  std::set<std::string> tags;
  std::istringstream lines(output);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string kind, t, tag;
    if (words >> kind >> t >> tag && kind == "RECV" && (topic.empty() || t == topic)) tags.insert(tag);
  }
  return tags;
}

// "COUNT <topic> <tag> <n>": samples of `tag` received on `topic`.
long Count(const std::string& output, const std::string& topic, const std::string& tag) {
  std::istringstream lines(output);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string kind, t, g;
    long n = 0;
    if (words >> kind >> t >> g >> n && kind == "COUNT" && t == topic && g == tag) return n;
  }
  return 0;
}

struct Peer {
  std::string name;
  std::unique_ptr<ChildProcess> process;
  std::string output;  // everything it printed, once stopped
};

TEST(SecuredPipeline, RobotAndWorkstationTalkWhileAttackersGetNothingThrough) {
  REQUIRE_MATERIAL();
  const Material& m = GetMaterial();
  const std::string frames = topics::kFrames.name;
  const std::string poses = topics::kCameraPose.name;
  const std::string requests = topics::kPlanRequest.name;
  const std::string results = topics::kPlanResult.name;
  const std::string domain = std::to_string(testing::TestDomain());
  auto start = [&](const std::string& tag, const std::string& security, std::vector<std::string> args) {
    std::vector<std::string> argv{PeerPath(), "--domain", domain, "--tag", tag};
    if (!security.empty()) {
      argv.push_back("--security");
      argv.push_back(security);
    }
    argv.insert(argv.end(), args.begin(), args.end());
    return Peer{tag, std::make_unique<ChildProcess>(argv), ""};
  };
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Peer> peers;
  // The secured pipeline.
  peers.push_back(start("robot", (m.project / "robot").string(),
                        {"--publish", frames, "--publish", poses, "--subscribe", poses, "--subscribe", results}));
  peers.push_back(start("ws", (m.project / "workstation").string(),
                        {"--publish", results, "--publish", requests, "--subscribe", frames, "--subscribe", poses,
                         "--subscribe", requests, "--subscribe", results}));
  // No credentials at all, and a plain witness that shows the intruder's traffic is real.
  peers.push_back(start("intruder", "", {"--publish", poses, "--publish", requests, "--publish", results,
                                         "--subscribe", frames, "--subscribe", poses, "--subscribe", results}));
  peers.push_back(start("witness", "", {"--publish", frames, "--subscribe", poses, "--subscribe", requests}));
  // Self-consistent credentials of another CA.
  peers.push_back(start("foreign", (m.foreign / "workstation").string(),
                        {"--publish", requests, "--publish", results, "--subscribe", frames, "--subscribe", results}));
  // The robot's identity with permissions forged by another CA (locally it may publish plans).
  peers.push_back(start("forged", m.forged.string(),
                        {"--publish", results, "--publish", requests, "--subscribe", frames, "--subscribe", results}));
  // The robot's real credentials, trying to act as the workstation.
  peers.push_back(start("rogue", (m.project / "robot").string(),
                        {"--publish", results, "--publish", requests, "--subscribe", frames, "--subscribe", requests}));
  auto peer = [&](const std::string& name) -> Peer& {
    for (auto& p : peers) {
      if (p.name == name) return p;
    }
    throw std::logic_error("no peer " + name);
  };

  // Positive: everything that should arrive does (and the attackers' endpoints demonstrably work).
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"ws", "RECV " + frames + " robot"},        {"ws", "RECV " + poses + " robot"},
      {"robot", "RECV " + results + " ws"},       {"ws", "RECV " + requests + " ws"},
      {"witness", "RECV " + poses + " intruder"}, {"witness", "RECV " + requests + " intruder"},
      {"intruder", "RECV " + frames + " witness"}, {"foreign", "RECV " + results + " foreign"},
      {"forged", "RECV " + results + " forged"},  {"rogue", "RECV " + frames + " robot"},
  };
  for (const auto& [name, line] : expected) {
    EXPECT_TRUE(peer(name).process->WaitForOutput(line, 25s))
        << name << " never printed '" << line << "'\n" << peer(name).process->Output() << peer(name).process->ErrorOutput();
  }
  const double ready_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Every peer has been publishing at 10 Hz since discovery; give the attackers 5 s more of it.
  std::this_thread::sleep_for(5s);
  for (auto& p : peers) p.process->CloseStdin();
  for (auto& p : peers) {
    EXPECT_EQ(p.process->Wait(15s), 0) << p.name << "\n" << p.process->ErrorOutput();
    p.output = p.process->Output();
  }
  std::cout << "secured peers and attackers ready after " << ready_s << " s\n";

  const std::string& robot = peer("robot").output;
  const std::string& ws = peer("ws").output;
  // The secured path carried a stream, not a lucky sample.
  EXPECT_GE(Count(ws, frames, "robot"), 20) << ws;
  EXPECT_GE(Count(ws, poses, "robot"), 20) << ws;
  EXPECT_GE(Count(robot, results, "ws"), 20) << robot;
  // Nothing of an attacker reached the robot or the workstation.
  EXPECT_EQ(Received(robot), (std::set<std::string>{"robot", "ws"})) << robot;
  EXPECT_EQ(Received(ws), (std::set<std::string>{"robot", "ws"})) << ws;
  // Nothing of the robot or the workstation reached an attacker (only their own or plain data).
  EXPECT_EQ(Received(peer("intruder").output), (std::set<std::string>{"intruder", "witness"})) << peer("intruder").output;
  EXPECT_EQ(Received(peer("witness").output), (std::set<std::string>{"intruder"})) << peer("witness").output;
  EXPECT_EQ(Received(peer("foreign").output), (std::set<std::string>{"foreign"})) << peer("foreign").output;
  EXPECT_EQ(Received(peer("forged").output), (std::set<std::string>{"forged"})) << peer("forged").output;
  // The robot's credentials do not let it publish plans or requests, nor read requests.
  const std::string& rogue = peer("rogue").output;
  EXPECT_NE(rogue.find("REFUSED " + results + ": cannot create writer on " + results), std::string::npos) << rogue;
  EXPECT_NE(rogue.find("not permitted to publish it by the DDS Security permissions"), std::string::npos) << rogue;
  EXPECT_NE(rogue.find("REFUSED " + requests + ": cannot create writer on " + requests), std::string::npos) << rogue;
  EXPECT_NE(rogue.find("REFUSED " + requests + ": cannot create reader on " + requests), std::string::npos) << rogue;
  EXPECT_EQ(rogue.find("WRITER " + results), std::string::npos) << rogue;
  EXPECT_EQ(Received(rogue), (std::set<std::string>{"robot"})) << rogue;
  // The forged permissions did let it create the writer locally: the workstation-side check of
  // remote permissions is what kept its plans out.
  EXPECT_NE(peer("forged").output.find("WRITER " + results), std::string::npos);
}

// The robot streams full-size frames while workstation readers come and go (a restarted
// service): the robot must keep running. With rtps_protection_kind ENCRYPT, Fast DDS 2.9.1
// aborts the writer's process here about every second time a reader leaves.
TEST(SecuredPipeline, WriterSurvivesReadersLeaving) {
  REQUIRE_MATERIAL();
  const Material& m = GetMaterial();
  const std::string domain = std::to_string(testing::TestDomain());
  const std::string frames = topics::kFrames.name;
  ChildProcess robot({PeerPath(), "--domain", domain, "--tag", "robot", "--security", (m.project / "robot").string(),
                      "--publish", frames, "--frame-size", "640x480", "--period-ms", "10"});
  ASSERT_TRUE(robot.WaitForOutput("READY", 20s)) << robot.Output();
  for (int round = 0; round < 3; ++round) {
    ChildProcess ws({PeerPath(), "--domain", domain, "--tag", "ws", "--security", (m.project / "workstation").string(),
                     "--subscribe", frames});
    EXPECT_TRUE(ws.WaitForOutput("RECV " + frames + " robot", 20s)) << "round " << round << "\n" << ws.Output();
    std::this_thread::sleep_for(500ms);
    ws.CloseStdin();
    EXPECT_EQ(ws.Wait(15s), 0) << ws.ErrorOutput();
    EXPECT_GE(Count(ws.Output(), frames, "robot"), 5) << ws.Output();
    std::this_thread::sleep_for(500ms);  // the robot goes on writing while the reader is removed
    ASSERT_TRUE(robot.Running()) << "the robot died after reader " << round << " left\n" << robot.Output()
                                 << robot.ErrorOutput();
  }
  robot.CloseStdin();
  EXPECT_EQ(robot.Wait(15s), 0) << robot.Output() << robot.ErrorOutput();
}

// A real service, secured through --security: terrain-pose-bridge with the robot's credentials
// turns the robot's frames into poses the workstation receives; with the workstation's it may not
// publish poses and stops with the permissions error.
TEST(SecuredPipeline, PoseBridgeRunsSecuredOnlyWithTheRobotsCredentials) {
  REQUIRE_MATERIAL();
  const Material& m = GetMaterial();
  const std::string domain = std::to_string(testing::TestDomain());
  const std::string bridge = testing::BinDir() + "/terrain-pose-bridge";
  const std::string poses = topics::kCameraPose.name;

  std::string out;
  EXPECT_EQ(RunTool({bridge, "--stdin", "--domain", domain, "--security", (m.project / "workstation").string()}, &out), 1);
  EXPECT_NE(out.find("cannot create writer on " + poses), std::string::npos) << out;
  EXPECT_NE(out.find("not permitted to publish it by the DDS Security permissions of " +
                     (m.project / "workstation").string()),
            std::string::npos) << out;

  ChildProcess ws({PeerPath(), "--domain", domain, "--tag", "ws", "--security", (m.project / "workstation").string(),
                   "--subscribe", poses});
  ChildProcess intruder({PeerPath(), "--domain", domain, "--tag", "intruder", "--subscribe", poses});
  ChildProcess robot({PeerPath(), "--domain", domain, "--tag", "robot", "--security", (m.project / "robot").string(),
                      "--publish", topics::kFrames.name});
  ChildProcess service({bridge, "--stdin", "--domain", domain, "--security", (m.project / "robot").string()});
  // A trajectory covering every frame stamp the peer publishes (n * 33 ms).
  ASSERT_TRUE(service.WriteStdin("0.0 0 0 0 0 0 0 1\n1000.0 1 0 0 0 0 0 1\n"));
  EXPECT_TRUE(ws.WaitForOutput("RECV " + poses + " stream:stdin", 25s))
      << ws.Output() << service.ErrorOutput() << service.Output();
  std::this_thread::sleep_for(3s);
  for (ChildProcess* p : {&ws, &intruder}) {
    p->CloseStdin();
    EXPECT_EQ(p->Wait(15s), 0);
  }
  EXPECT_GE(Count(ws.Output(), poses, "stream:stdin"), 10) << ws.Output();
  EXPECT_TRUE(Received(intruder.Output()).empty()) << intruder.Output();
  EXPECT_NE((service.ErrorOutput() + service.Output()).find("DDS Security on"), std::string::npos);
}

}  // namespace
}  // namespace terrain
