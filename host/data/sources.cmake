set(gladius_data_sources
  data/dataset.cpp
  data/hdf5_types.cpp
  data/hdf5_storage.cpp
  data/minari_reader.cpp
  data/minari_spaces.cpp
  data/minari_writer.cpp
)
