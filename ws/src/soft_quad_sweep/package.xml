<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_quad_sweep</name>
  <version>0.1.0</version>
  <description>Gait parameter sweeps over the trial API (the paper's Table IV grid), local process pools, a Dask cluster or Dask workers as SLURM jobs (dask-jobqueue), resumable result files, Table V-style reports with heatmaps, and an Optuna gait optimiser (speed, cost of transport).</description>
  <maintainer email="maintainers@soft-quad.dev">soft_quad maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- the libraries a sweep drives -->
  <exec_depend>soft_quad_core</exec_depend>
  <exec_depend>soft_quad_gait</exec_depend>
  <exec_depend>soft_quad_sim</exec_depend>
  <exec_depend>soft_quad_pneumatics</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- PyPI-only: rosdistro has no keys for these; they are defined in ws/rosdep.yaml
       (register it as a rosdep source, see that file's header) -->
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-dask-jobqueue-pip</exec_depend>
  <exec_depend>python3-optuna-pip</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
