<?xml version="1.0" encoding="utf-8"?>
<!-- An OSP system of this project's plant and controller FMUs and one FMU from another generator
     (gain2.fmu, written in C in tests/foreign: y = k u), run by `uvms-cosim run` and by libcosim.
     The aiauv holds its initial pose: the controller's references are constant initial values (the
     paper scenario's at t = 0), and `depth` reads the plant's p[3] (down) as a height, k = -1.
       uvms-cosim build   (writes fmus/dist/UVMSPlant_aiauv.fmu, ...)
       python tests/foreign_fmus.py gain2 examples/osp-system/gain2.fmu
       uvms-cosim run examples/osp-system/OspSystemStructure.xml (a stop time: see the README) -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>0.01</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="plant" source="../../fmus/dist/UVMSPlant_aiauv.fmu" stepSize="0.01">
      <InitialValues>
        <InitialValue variable="theta_start[1]"><Real value="-0.3"/></InitialValue>
        <InitialValue variable="theta_start[2]"><Real value="-0.8"/></InitialValue>
        <InitialValue variable="theta_start[3]"><Real value="-1.0"/></InitialValue>
        <InitialValue variable="theta_start[4]"><Real value="-1.0"/></InitialValue>
        <InitialValue variable="theta_start[5]"><Real value="-1.0"/></InitialValue>
        <InitialValue variable="theta_start[6]"><Real value="-0.8"/></InitialValue>
        <InitialValue variable="theta_start[7]"><Real value="-1.0"/></InitialValue>
        <InitialValue variable="theta_start[8]"><Real value="-0.1"/></InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="controller" source="../../fmus/dist/TaskPriorityController_paper_aiauv.fmu" stepSize="0.01">
      <InitialValues>
        <InitialValue variable="cg.x_d[1]"><Real value="0.7994605637398827"/></InitialValue>
        <InitialValue variable="cg.x_d[2]"><Real value="-0.5012129845047675"/></InitialValue>
        <InitialValue variable="cg.x_d[3]"><Real value="0.6128061989175823"/></InitialValue>
        <InitialValue variable="ee.x_d[1]"><Real value="-0.20681585077117637"/></InitialValue>
        <InitialValue variable="ee.x_d[2]"><Real value="-0.07624841574991459"/></InitialValue>
        <InitialValue variable="ee.x_d[3]"><Real value="0.7224962322141197"/></InitialValue>
        <InitialValue variable="ee.x_d[4]"><Real value="0.48878693280589763"/></InitialValue>
        <InitialValue variable="ee.x_d[5]"><Real value="0.20190808122914197"/></InitialValue>
        <InitialValue variable="ee.x_d[6]"><Real value="0.5904939656734519"/></InitialValue>
        <InitialValue variable="ee.x_d[7]"><Real value="0.6096206505326155"/></InitialValue>
        <InitialValue variable="tail.x_d[1]"><Real value="0.0"/></InitialValue>
        <InitialValue variable="tail.x_d[2]"><Real value="0.0"/></InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="depth" source="gain2.fmu" stepSize="0.01">
      <InitialValues>
        <InitialValue variable="k"><Real value="-1.0"/></InitialValue>
      </InitialValues>
    </Simulator>
  </Simulators>
  <Connections>
    <VariableConnection><Variable simulator="plant" name="p[1]"/><Variable simulator="controller" name="p[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="p[2]"/><Variable simulator="controller" name="p[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="p[3]"/><Variable simulator="controller" name="p[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="q[1]"/><Variable simulator="controller" name="q[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="q[2]"/><Variable simulator="controller" name="q[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="q[3]"/><Variable simulator="controller" name="q[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="q[4]"/><Variable simulator="controller" name="q[4]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[1]"/><Variable simulator="controller" name="theta[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[2]"/><Variable simulator="controller" name="theta[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[3]"/><Variable simulator="controller" name="theta[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[4]"/><Variable simulator="controller" name="theta[4]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[5]"/><Variable simulator="controller" name="theta[5]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[6]"/><Variable simulator="controller" name="theta[6]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[7]"/><Variable simulator="controller" name="theta[7]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta[8]"/><Variable simulator="controller" name="theta[8]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="nu[1]"/><Variable simulator="controller" name="nu[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="nu[2]"/><Variable simulator="controller" name="nu[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="nu[3]"/><Variable simulator="controller" name="nu[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="nu[4]"/><Variable simulator="controller" name="nu[4]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="nu[5]"/><Variable simulator="controller" name="nu[5]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="nu[6]"/><Variable simulator="controller" name="nu[6]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[1]"/><Variable simulator="controller" name="theta_dot[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[2]"/><Variable simulator="controller" name="theta_dot[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[3]"/><Variable simulator="controller" name="theta_dot[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[4]"/><Variable simulator="controller" name="theta_dot[4]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[5]"/><Variable simulator="controller" name="theta_dot[5]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[6]"/><Variable simulator="controller" name="theta_dot[6]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[7]"/><Variable simulator="controller" name="theta_dot[7]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="theta_dot[8]"/><Variable simulator="controller" name="theta_dot[8]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[1]"/><Variable simulator="plant" name="tau_thr[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[2]"/><Variable simulator="plant" name="tau_thr[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[3]"/><Variable simulator="plant" name="tau_thr[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[4]"/><Variable simulator="plant" name="tau_thr[4]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[5]"/><Variable simulator="plant" name="tau_thr[5]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[6]"/><Variable simulator="plant" name="tau_thr[6]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[7]"/><Variable simulator="plant" name="tau_thr[7]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[8]"/><Variable simulator="plant" name="tau_thr[8]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_thr[9]"/><Variable simulator="plant" name="tau_thr[9]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[1]"/><Variable simulator="plant" name="tau_joint[1]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[2]"/><Variable simulator="plant" name="tau_joint[2]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[3]"/><Variable simulator="plant" name="tau_joint[3]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[4]"/><Variable simulator="plant" name="tau_joint[4]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[5]"/><Variable simulator="plant" name="tau_joint[5]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[6]"/><Variable simulator="plant" name="tau_joint[6]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[7]"/><Variable simulator="plant" name="tau_joint[7]"/></VariableConnection>
    <VariableConnection><Variable simulator="controller" name="tau_joint[8]"/><Variable simulator="plant" name="tau_joint[8]"/></VariableConnection>
    <VariableConnection><Variable simulator="plant" name="p[3]"/><Variable simulator="depth" name="u"/></VariableConnection>
  </Connections>
</OspSystemStructure>
