// terrain-classifier: labels of the semantic octree's classification blocks. Subscribes
// terrain/block_features, publishes terrain/block_labels (label + class probabilities per
// block), one replica of N sharing the map's shards (services/classifier/README.md).
//   terrain-classifier --model MODELDIR [--method rt_crf] [--replica-index 0 --replica-count 2]
#include <iostream>
#include <thread>

#include "services/classifier/classifier_service_options.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/classifier/model.h"
#include "terrain/classifier_node/classifier_node.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

int main(int argc, char** argv) {
  namespace node = terrain::classifier_node;
  terrain::CommandLine cli(node::kServiceName,
                           "Classifies the octree's blocks (terrain/block_features) into terrain "
                           "classes and publishes their labels (terrain/block_labels).");
  terrain::service::AddServiceOptions(&cli, terrain::service::DeployPath("config/classifier.pbtxt"));
  cli.AddOption("model", "DIR", "model directory written by `terrain train`");
  cli.AddOption("method", "NAME", "svm, rt or rt_crf");
  cli.AddOption("replica-index", "I", "this replica's index, 0 .. count-1");
  cli.AddOption("replica-count", "N", "number of replicas sharing the shards");
  cli.AddOption("peer-timeout", "S", "a peer silent this long [s] is dead; its shards are taken over");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::classifier::ClassifierServiceOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    if (cli.Has("model")) options.set_model_directory(cli.Get("model"));
    if (cli.Has("method")) options.set_method(cli.Get("method"));
    if (cli.Has("replica-index")) options.mutable_replica()->set_index(static_cast<int>(cli.GetInt("replica-index")));
    if (cli.Has("replica-count")) options.mutable_replica()->set_count(static_cast<int>(cli.GetInt("replica-count")));
    if (cli.Has("peer-timeout")) options.mutable_replica()->set_peer_timeout_s(cli.GetDouble("peer-timeout"));
    terrain::config::Validate(options, "command line");
    node::ValidateServiceOptions(options);
  } catch (const std::exception& e) {
    std::cerr << node::kServiceName << ": " << e.what() << "\n";
    return 2;
  }
  terrain::classifier::TerrainModel model;
  if (options.model_directory().empty()) {
    std::cerr << node::kServiceName
              << ": no model directory (give --model DIR or model_directory in the config)\n";
    return 1;
  }
  try {
    model = terrain::classifier::LoadModel(
        options.model_directory(),
        terrain::classifier::FeatureLayout::ByName(options.classifier().layout()),
        terrain::classes::Catalogue::ByName(options.classifier().catalogue()));
  } catch (const std::exception& e) {
    std::cerr << node::kServiceName << ": cannot use the model: " << e.what() << "\n";
    return 1;
  }
  try {
    terrain::InstallShutdownHandler();
    terrain::transport::Participant participant(options.transport());
    terrain::service::ServiceStatus status;
    node::ClassifierNode classifier_node(participant, options, std::move(model), status);
    terrain::service::HeartbeatPublisher heartbeat(
        participant, node::kServiceName, status,
        std::chrono::milliseconds(static_cast<int64_t>(options.replica().heartbeat_period_s() * 1000.0)));
    status.SetState(terrain::msg::system::SERVICE_RUNNING);
    std::cout << "ready" << std::endl;
    terrain::service::RunUntilShutdown(
        options.logging().progress_period_s(),
        [&] {
          // Polls its queue; busy, it goes on at once (labels out as soon as they are computed).
          if (classifier_node.Process() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        },
        [&] {
          terrain::log::Info("classifier")
              << "shards " << node::ToString(classifier_node.owned()) << ": "
              << classifier_node.regions_owned() << " regions, " << classifier_node.published()
              << " label batches published, " << classifier_node.rejected() << " batches refused";
        });
    terrain::log::Info("classifier") << "stopped after " << classifier_node.published()
                                     << " label batches";
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("classifier") << e.what();
    return 1;
  }
}
