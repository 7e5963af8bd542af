set(gladius_data_sources
  data/dataset.cpp
  data/minari_reader.cpp
  data/minari_writer.cpp
)
