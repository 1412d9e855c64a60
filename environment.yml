# Conda environment with the same dependencies as pyproject.toml.
# conda env create -f environment.yml && conda activate midsurf && pip install -e ".[notebooks,test]"
name: midsurf
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy>=1.26
  - scipy>=1.11
  - matplotlib>=3.8
  - tqdm>=4.66
  - meshio>=5.3
  - pyvista>=0.43
  - gmsh>=4.12
  - python-gmsh>=4.12
  - xgboost>=2.0
  - dask>=2024.1
  - distributed>=2024.1
  - jupyterlab>=4
  - ipywidgets>=8
  - jupytext>=1.16
  - nbclient>=0.10
  - nbformat>=5.9
  - ipykernel>=6
  - pytest>=8
  - hypothesis>=6.100
  - pip
  - pip:
      # torch first and pinned: the CPU build; an unpinned torch pulls a CUDA build
      - torch==2.13.0
      - torch-geometric>=2.5
      - cadquery>=2.4
      - embreex>=4.3
      - scikit-fem>=10
      - pyfe3d>=0.6
      - pypardiso>=0.4
      - trame>=3
      - trame-vtk>=2.8
      - trame-vuetify>=2.7
      - trame-pyvista>=0.3
      - anywidget>=0.9
